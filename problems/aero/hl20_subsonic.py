#!/usr/bin/env python3
"""Writes hl20_subsonic.json (schema touchdown.aero/1) from the published
polynomials of NASA TM-4302 (Jackson and Cruz, 1992): the HL-20's basic
body-axis coefficients CN, CA, Cm at zero sideslip, the symmetric wing-flap
("elevator") and lower ("positive") body-flap effectiveness, and the pitch
damping table. README.md beside this file says where each number comes from
and what was assumed.

Run from anywhere with python3 (standard library only); the output is
deterministic, so a re-run reproduces the committed file byte for byte.
"""

import json
import math
import os

FT = 0.3048  # m per ft (exact)
LB = 0.45359237  # kg per lb (exact)
SLUG_FT2 = 14.593902937 * FT * FT  # kg m^2 per slug ft^2

# TM-4302 basic coefficients at zero sideslip: polynomials in alpha (deg)
# with terms alpha^0 .. alpha^6. Body axes: CN normal (up), CA axial (aft),
# Cm about the moment reference point (0.54 of the body length), nose-up.
CN0 = [-9.025e-2, 4.070e-2, 3.094e-5, 1.564e-5, -1.386e-6, 2.545e-8, -1.189e-10]
CM0 = [2.632e-2, -2.226e-3, -1.859e-5, 6.001e-7, 1.828e-7, -9.733e-9, 1.710e-10]
CA0 = [7.362e-2, -2.560e-4, -2.208e-4, -2.262e-6, 2.966e-7, -3.640e-9, 9.388e-12]

# Symmetric wing flaps (elevator), per deg of deflection (+ trailing edge
# down): polynomials in alpha with terms alpha^0 .. alpha^4.
CN_DE = [5.140e-3, 3.683e-5, -6.092e-6, 2.818e-9, -2.459e-9]
CM_DE = [-1.903e-3, -1.593e-5, 2.611e-6, 5.116e-8, -1.626e-9]
CA_DE = [-1.854e-4, 2.830e-6, -6.966e-7, 1.323e-7, -2.758e-9]

# Lower ("positive") body flaps, per deg (+ trailing edge down): even
# polynomials in alpha with terms alpha^0, alpha^2, alpha^4.
CN_DFP = [3.779e-3, -7.017e-7, 1.400e-10]
CM_DFP = [-9.896e-4, -1.494e-9, 6.303e-11]
CA_DFP = [1.310e-4, 1.565e-6, -1.542e-9]

# Pitch damping Cmq (per rad of q cbar / (2 V)) against alpha (deg).
CMQ_ALPHA = [0, 5, 10, 12, 14, 16, 18, 20, 22, 25, 30]
CMQ = [-0.203, -0.158, -0.116, -0.176, -0.176, -0.175, -0.174, -0.252, -0.299, -0.571, -0.800]

# Reference geometry (TM-4302): area 286.45 ft^2, longitudinal reference
# length (the body length) 28.24 ft, span 13.89 ft.
S_REF = 286.45 * FT * FT
CBAR = 28.24 * FT
SPAN = 13.89 * FT

ALPHA = [float(a) for a in range(-10, 31)]  # the memo's range, 1 deg apart
MACH = [0.08, 0.98]  # compressibility ignored: the same values at every Mach
ELEVON = [-30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0]  # wing-flap travel
BODYFLAP = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]  # lower-flap travel


def poly(c, a):
    return sum(ci * a**i for i, ci in enumerate(c))


def even_poly(c, a):
    return sum(ci * a ** (2 * i) for i, ci in enumerate(c))


def rotate(cn, ca, a):
    """Body-axis (CN, CA) to stability-axis (CL, CD) at alpha a deg."""
    r = math.radians(a)
    return cn * math.cos(r) - ca * math.sin(r), cn * math.sin(r) + ca * math.cos(r)


def r6(x):
    # 9 significant digits: far below the memo's 4, and stable as text.
    return float(f"{x:.9g}") + 0.0


def clean():
    out = {"CL": [], "CD": [], "Cm": []}
    for a in ALPHA:
        cl, cd = rotate(poly(CN0, a), poly(CA0, a), a)
        out["CL"].append(r6(cl))
        out["CD"].append(r6(cd))
        out["Cm"].append(r6(poly(CM0, a)))
    return out


def increment(cn, ca, cm, deflections, ev):
    """Per-deflection tables [alpha][delta] of dCL, dCD, dCm (linear in delta)."""
    out = {"CL": [], "CD": [], "Cm": []}
    for a in ALPHA:
        rows = {"CL": [], "CD": [], "Cm": []}
        for d in deflections:
            dcl, dcd = rotate(ev(cn, a) * d, ev(ca, a) * d, a)
            rows["CL"].append(r6(dcl))
            rows["CD"].append(r6(dcd))
            rows["Cm"].append(r6(ev(cm, a) * d))
        for k in out:
            out[k].append(rows[k])
    return out


def table2(values):
    return {"axes": ["mach", "alpha_deg"], "mach": MACH, "alpha_deg": ALPHA, "values": [values] * len(MACH)}


def table3(name, deflections, values):
    return {
        "axes": ["mach", "alpha_deg", name],
        "mach": MACH,
        "alpha_deg": ALPHA,
        name: deflections,
        "values": [values] * len(MACH),
    }


def cmq_table():
    # Below alpha 0 the memo has no entry: its alpha-0 value is held.
    alphas = [-10.0, -5.0] + [float(a) for a in CMQ_ALPHA]
    values = [CMQ[0], CMQ[0]] + CMQ
    return {"axes": ["mach", "alpha_deg"], "mach": MACH, "alpha_deg": alphas, "values": [values] * len(MACH)}


def main():
    c = clean()
    de = increment(CN_DE, CA_DE, CM_DE, ELEVON, poly)
    dfp = increment(CN_DFP, CA_DFP, CM_DFP, BODYFLAP, even_poly)
    body_length = CBAR
    xcg, xrp = 0.555, 0.54
    doc = {
        "schema": "touchdown.aero/1",
        "name": "HL-20 lifting body, subsonic longitudinal aerodynamics (NASA TM-4302)",
        "source": "Jackson, E. B. and Cruz, C. I., Preliminary Subsonic Aerodynamic Model for Simulation "
        "Studies of the HL-20 Lifting Body, NASA TM-4302, 1992: the published polynomial fits of the "
        "basic body-axis CN, CA, Cm (zero sideslip), the symmetric wing-flap and lower body-flap "
        "effectiveness, and the Cmq table, sampled by hl20_subsonic.py. CL and CD are rotated from CN "
        "and CA: CL = CN cos(a) - CA sin(a), CD = CN sin(a) + CA cos(a). Mass properties: NASA "
        "TM-107580. Gear drag and gear geometry are assumptions (README.md).",
        "units": {
            "angles": "deg",
            "lengths": "m",
            "coefficients": "dimensionless on S_ref (and cbar for Cm)",
            "Cmq": "per rad, multiplies q*cbar/(2*V)",
        },
        "conventions": {
            "alpha": "positive nose-up",
            "Cm": "about the moment reference point (MRP, 0.54 of the body length from the nose), positive nose-up",
            "elevon": "symmetric wing flaps (the memo's elevator), positive trailing edge down",
            "bodyflap": "the two lower body flaps together (the memo's positive body flaps), positive "
            "trailing edge down, 0..60 deg; the upper flaps stay at 0",
            "increments": "dCL/dCD/dCm tables are added to the clean tables at the same Mach and alpha; "
            "the memo's control effectiveness is linear in deflection",
            "mach": "the memo ignores compressibility: every table has the same values at both Mach "
            "breakpoints",
            "ground_effect": "none: the memo's ground-effect increments (scaled from Shuttle data) are "
            "not in this file",
            "outside_the_grid": "alpha -10..30 deg (the memo's range); Cmq below alpha 0 holds its "
            "alpha-0 value",
        },
        "reference": {
            "S_ref_m2": r6(S_REF),
            "cbar_m": r6(CBAR),
            "span_m": r6(SPAN),
            "mrp": "0.54 of the 28.24 ft body length from the nose",
        },
        "vehicle_defaults": {
            "note": "TM-107580 mass properties (19 100 lb, Iy 33 594 slug ft^2, CG at 0.555 of the body "
            "length) and actuator rates (20 deg/s); gear positions assumed (README.md); wing area, chord "
            "and span the reference's",
            "mass_kg": r6(19100 * LB),
            "Iy_kgm2": r6(33594 * SLUG_FT2),
            "mrp_rel_cg_m": {"forward": r6((xcg - xrp) * body_length), "up": 0.0},
            # Assumed: the Shuttle's gear in fractions of the body length
            # (README.md).
            "main_gear_rel_cg_m": {"aft": 0.6138, "below": 1.3475},
            "nose_gear_rel_cg_m": {"forward": 3.885, "below": 0.9873},
            # Wing flaps +-30 deg, the two lower body flaps 0..60 deg, both
            # at TM-107580's actuator rate limit of 20 deg/s; named as the
            # vehicle has them (the elevon slot is its wing flaps).
            "surfaces": {
                "elevon": {"name": "wing flaps (elevon)", "travel_deg": [-30.0, 30.0], "rate_degps": 20.0},
                "bodyflap": {"name": "lower body flaps", "travel_deg": [0.0, 60.0], "rate_degps": 20.0},
            },
        },
        "tables": {
            "CL": table2(c["CL"]),
            "CD": table2(c["CD"]),
            "Cm": table2(c["Cm"]),
            "dCL_elevon": table3("elevon_deg", ELEVON, de["CL"]),
            "dCD_elevon": table3("elevon_deg", ELEVON, de["CD"]),
            "dCm_elevon": table3("elevon_deg", ELEVON, de["Cm"]),
            "dCL_bodyflap": table3("bodyflap_deg", BODYFLAP, dfp["CL"]),
            "dCD_bodyflap": table3("bodyflap_deg", BODYFLAP, dfp["CD"]),
            "dCm_bodyflap": table3("bodyflap_deg", BODYFLAP, dfp["Cm"]),
            "Cmq": cmq_table(),
            "dCD_gear_down": 0.0215,
        },
    }
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "hl20_subsonic.json")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    os.replace(tmp, path)


if __name__ == "__main__":
    main()
