//! Finds Debian's Ipopt (coinor-libipopt-dev) with pkg-config and generates
//! bindings to its C interface with bindgen.
//!
//! Only `ipopt` is linked: Debian's `ipopt.pc` also lists static-only
//! libraries (`-lblas`, `-ldmumps_seq`, ...) that the shared `libipopt.so`
//! already pulls in and whose `-dev` packages are usually absent.

use std::env;
use std::path::PathBuf;
use std::process::exit;

const INSTALL_HINT: &str =
    "install them with: apt-get install -y coinor-libipopt-dev libclang-dev pkg-config";

fn fail(what: &str) -> ! {
    eprintln!("touchdown build: {what}; {INSTALL_HINT}");
    println!("cargo:warning=touchdown build: {what}; {INSTALL_HINT}");
    exit(1);
}

fn main() {
    println!("cargo:rerun-if-changed=src/ipopt/wrapper.h");
    println!("cargo:rerun-if-changed=build.rs");

    if std::process::Command::new("pkg-config").arg("--version").output().is_err() {
        fail("pkg-config is not installed");
    }
    let lib = match pkg_config::Config::new().cargo_metadata(false).atleast_version("3.11").probe("ipopt") {
        Ok(lib) => lib,
        Err(e) => fail(&format!(
            "Ipopt >= 3.11 was not found by pkg-config ({})",
            e.to_string().lines().next().unwrap_or("no detail")
        )),
    };
    for dir in &lib.link_paths {
        println!("cargo:rustc-link-search=native={}", dir.display());
    }
    println!("cargo:rustc-link-lib=dylib=ipopt");
    // Our `dmumps_c` (src/ipopt/mumps.rs) is exported from every executable,
    // so that libipopt's calls of MUMPS bind to it first.
    println!("cargo:rustc-link-arg=-Wl,--export-dynamic-symbol=dmumps_c");

    let mut builder = bindgen::Builder::default()
        .header("src/ipopt/wrapper.h")
        .allowlist_function("CreateIpoptProblem")
        .allowlist_function("FreeIpoptProblem")
        .allowlist_function("AddIpopt(Str|Num|Int)Option")
        .allowlist_function("OpenIpoptOutputFile")
        .allowlist_function("SetIpoptProblemScaling")
        .allowlist_function("SetIntermediateCallback")
        .allowlist_function("IpoptSolve")
        .allowlist_type("ApplicationReturnStatus")
        .allowlist_type("DMUMPS_STRUC_C")
        .layout_tests(false)
        .generate_comments(false);
    for dir in &lib.include_paths {
        builder = builder.clang_arg(format!("-I{}", dir.display()));
    }
    // bindgen panics when libclang cannot be loaded; turn that into the one
    // clear line above instead of a backtrace.
    let generated = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || builder.generate()));
    let bindings = match generated {
        Ok(Ok(b)) => b,
        Ok(Err(e)) => fail(&format!("bindgen could not read IpStdCInterface.h or dmumps_c.h ({e})")),
        Err(_) => fail("libclang could not be loaded by bindgen"),
    };
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    if let Err(e) = bindings.write_to_file(out.join("ipopt_sys.rs")) {
        fail(&format!("could not write the bindings ({e})"));
    }
}
