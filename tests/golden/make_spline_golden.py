#!/usr/bin/env python3
"""Golden values for touchdown's tensor-product not-a-knot splines.

Independent implementation: scipy.interpolate.make_interp_spline(k=3), whose
default boundary condition is not-a-knot, applied axis by axis (last axis
first). Run once from the repository root; the output is committed:

    python3 tests/golden/make_spline_golden.py > tests/golden/splines.json
"""
import json

import numpy as np
from scipy.interpolate import make_interp_spline

TABLES = ["CL", "Cm", "dCm_elevon", "dCL_bodyflap", "dCD_ground_effect_elevon"]


def nested(axes, values, point, orders):
    """Evaluate the tensor-product interpolant (derivative orders per axis)."""
    v = np.asarray(values, dtype=float)
    for ax in reversed(range(len(axes))):
        spl = make_interp_spline(np.asarray(axes[ax]), v, k=3, axis=ax)
        v = spl(point[ax], nu=orders[ax])
    return float(v)


def main():
    data = json.load(open("problems/aero/shuttle_subsonic.json"))
    rng = np.random.default_rng(20261212)
    out = {"generator": "scipy " + __import__("scipy").__version__ + " make_interp_spline(k=3), axis by axis",
           "cases": []}
    for name in TABLES:
        t = data["tables"][name]
        axes = [t[a] for a in t["axes"]]
        d = len(axes)
        for _ in range(12):
            p = [float(rng.uniform(a[0], a[-1])) for a in axes]
            value = nested(axes, t["values"], p, [0] * d)
            grad = []
            for i in range(d):
                o = [0] * d
                o[i] = 1
                grad.append(nested(axes, t["values"], p, o))
            hess = [[0.0] * d for _ in range(d)]
            for i in range(d):
                for j in range(d):
                    o = [0] * d
                    o[i] += 1
                    o[j] += 1
                    hess[i][j] = nested(axes, t["values"], p, o)
            out["cases"].append({"table": name, "point": p, "value": value, "grad": grad, "hess": hess})
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
