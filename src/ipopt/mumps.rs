//! MUMPS's ordering strategy for IPOPT's KKT matrices, a control Ipopt
//! 3.11 leaves at MUMPS's default.
//!
//! IPOPT factorises the symmetric indefinite matrix
//! `[W + D, J'; J, -dc I]` whose constraint block is zero on the diagonal
//! (`dc = 0`) unless the Jacobian is rank deficient. MUMPS orders the
//! matrix's graph for fill alone, so it often reaches a constraint row
//! before the variables that pair with it; the zero pivot is then delayed
//! to the parent front, which grows. ICNTL(12) = 2 orders the compressed
//! graph instead: a maximum weighted matching pairs rows first and each
//! pair is ordered as one node, so the 2x2 pivots IPOPT needs are formed
//! where they are eliminated. Ipopt 3.11's MUMPS interface sets ICNTL(7)
//! (`mumps_pivot_order`) but has no option for ICNTL(12).
//!
//! This module therefore defines `dmumps_c`, MUMPS's C entry point, in the
//! program itself. `build.rs` exports it from every executable, so the
//! dynamic linker binds libipopt's calls to it ahead of libdmumps. It sets
//! ICNTL(12) before each analysis and forwards every call to MUMPS's own
//! `dmumps_c`, the next definition in the lookup order (`dlsym` with
//! `RTLD_NEXT`). The value comes from the problem file's
//! `solver.mumps_ordering_strategy`; [`calls`] counts the calls that came
//! through, so a test sees that the binding holds.

use super::sys::DMUMPS_STRUC_C;
use std::os::raw::{c_char, c_void};
use std::sync::atomic::{AtomicI32, AtomicU64, Ordering};
use std::sync::OnceLock;

/// ICNTL(12) for the analyses of the solve in progress (0 is MUMPS's own
/// automatic choice). Written under the solve lock, before IPOPT runs.
static STRATEGY: AtomicI32 = AtomicI32::new(0);

/// Calls of MUMPS that came through [`dmumps_c`].
static CALLS: AtomicU64 = AtomicU64::new(0);

/// ICNTL(12) as the last analysis received it (-1: none yet).
static LAST_ANALYSIS: AtomicI32 = AtomicI32::new(-1);

/// MUMPS's `job` values that begin with the analysis (1, 1+2, 1+2+3).
const ANALYSIS_JOBS: [i32; 3] = [1, 4, 6];

/// MUMPS's INFO(1) for an error it has no code for (returned when its own
/// entry point cannot be found, which leaves IPOPT to report a failed
/// factorisation rather than abort the program).
const INFO_UNKNOWN_ERROR: i32 = -999;

type Entry = unsafe extern "C" fn(*mut DMUMPS_STRUC_C);

extern "C" {
    fn dlsym(handle: *mut c_void, symbol: *const c_char) -> *mut c_void;
}

/// glibc's `RTLD_NEXT` pseudo-handle.
const RTLD_NEXT: *mut c_void = -1isize as *mut c_void;

/// MUMPS's own entry point.
fn next() -> Option<Entry> {
    static NEXT: OnceLock<Option<Entry>> = OnceLock::new();
    *NEXT.get_or_init(|| {
        // SAFETY: dlsym is called with glibc's RTLD_NEXT handle and a
        // NUL-terminated name; it only reads them.
        let p = unsafe { dlsym(RTLD_NEXT, c"dmumps_c".as_ptr()) };
        // SAFETY: a non-null result is the address of the library's
        // `void dmumps_c(DMUMPS_STRUC_C *)`, which has this signature.
        (!p.is_null()).then(|| unsafe { std::mem::transmute::<*mut c_void, Entry>(p) })
    })
}

/// Sets ICNTL(12) for the analyses that follow.
pub fn set_strategy(icntl12: i32) {
    STRATEGY.store(icntl12, Ordering::Relaxed);
}

/// How many MUMPS calls have come through this module in this process.
pub fn calls() -> u64 {
    CALLS.load(Ordering::Relaxed)
}

/// ICNTL(12) as the last analysis in this process received it.
pub fn last_analysis_strategy() -> Option<i32> {
    Some(LAST_ANALYSIS.load(Ordering::Relaxed)).filter(|&v| v >= 0)
}

/// MUMPS's C entry point, called by libipopt (see the module docs).
///
/// # Safety
/// `id` must be a valid MUMPS instance, as MUMPS itself requires.
#[no_mangle]
pub unsafe extern "C" fn dmumps_c(id: *mut DMUMPS_STRUC_C) {
    CALLS.fetch_add(1, Ordering::Relaxed);
    // SAFETY: the caller passes a live instance (MUMPS's own contract);
    // `job` and `icntl` are plain fields of it, written before MUMPS runs.
    unsafe {
        if ANALYSIS_JOBS.contains(&(*id).job) {
            let strategy = STRATEGY.load(Ordering::Relaxed);
            (*id).icntl[11] = strategy;
            LAST_ANALYSIS.store(strategy, Ordering::Relaxed);
        }
    }
    match next() {
        // SAFETY: the same pointer goes on to MUMPS, as the caller meant.
        Some(f) => unsafe { f(id) },
        // SAFETY: as above; `info` and `infog` are the instance's status.
        None => unsafe {
            (*id).info[0] = INFO_UNKNOWN_ERROR;
            (*id).infog[0] = INFO_UNKNOWN_ERROR;
        },
    }
}
