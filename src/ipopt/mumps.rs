//! The program's own MUMPS entry point, between libipopt and libdmumps:
//! it sets the ordering strategy for IPOPT's KKT matrices, a control Ipopt
//! 3.11 leaves at MUMPS's default, and skips the factorisations IPOPT would
//! reject for their inertia.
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
//!
//! The same entry point also spares IPOPT a factorisation it would throw
//! away. IPOPT's inertia correction factorises each iteration's matrix
//! first as it is, and only when that has too many negative eigenvalues
//! with a Hessian perturbation `delta_w`, starting from a third of the
//! previous iteration's. On the thesis grid a third of all iterations
//! need it, mostly in runs: in the first descent pass of 100 t /
//! 100 m² / XLD 2, 381 iterations followed a perturbed one, and in 372 of
//! them the unperturbed matrix had the wrong inertia again (372 of the
//! pass's 1034 factorisations). With [`set_skip_unperturbed`] on, the
//! first factorisation of an iteration is not run when the iteration
//! before took a perturbed step and IPOPT rejected a factorisation there
//! that MUMPS ran: MUMPS is reported to have found every pivot negative,
//! which IPOPT treats as wrong inertia and answers with its perturbed
//! trial (`Instance::decide` has the rule). Where the prediction holds,
//! IPOPT sees what it would have seen, so the iterates are the same to the
//! bit; where it fails, the step is taken with a small perturbation, as
//! IPOPT itself does throughout once it deems the Hessian degenerate.
//! Should IPOPT go on to solve with a matrix whose report it did not
//! check, the skipped factorisation is run before the solve.

use super::sys::DMUMPS_STRUC_C;
use std::os::raw::{c_char, c_void};
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

/// ICNTL(12) for the analyses of the solve in progress (0 is MUMPS's own
/// automatic choice). Written under the solve lock, before IPOPT runs.
static STRATEGY: AtomicI32 = AtomicI32::new(0);

/// Calls of MUMPS that came through [`dmumps_c`].
static CALLS: AtomicU64 = AtomicU64::new(0);

/// ICNTL(12) as the last analysis received it (-1: none yet).
static LAST_ANALYSIS: AtomicI32 = AtomicI32::new(-1);

/// MUMPS's `job` values that begin with the analysis (1, 1+2, 1+2+3).
const ANALYSIS_JOBS: [i32; 3] = [1, 4, 6];

/// MUMPS's `job` values: initialise an instance, end it, factorise, solve.
const JOB_INIT: i32 = -1;
const JOB_END: i32 = -2;
const JOB_FACTOR: i32 = 2;
const JOB_SOLVE: i32 = 3;

/// Whether the solve in progress skips predicted wrong-inertia
/// factorisations (see the module docs).
static SKIP: AtomicBool = AtomicBool::new(false);

/// IPOPT iterations ended in this process (the intermediate callback's
/// count): a factorisation is an iteration's first when its instance last
/// factorised under an earlier count.
static ITERATIONS: AtomicU64 = AtomicU64::new(0);

/// Whether the iteration that ended last took a perturbed step.
static LAST_PERTURBED: AtomicBool = AtomicBool::new(false);

/// Factorisations run by MUMPS, and skipped.
static FACTORISATIONS: AtomicU64 = AtomicU64::new(0);
static SKIPPED: AtomicU64 = AtomicU64::new(0);

/// What the skipping needs to know of one MUMPS instance (IPOPT keeps one
/// for its problem and one for the restoration phase).
#[derive(Debug, Clone, Copy)]
struct Instance {
    /// The instance's address.
    id: usize,
    /// [`ITERATIONS`] at its last factorisation.
    iteration: u64,
    /// A skipped factorisation not yet run.
    pending: bool,
    /// IPOPT refactorised after a factorisation MUMPS ran, in the
    /// iteration of the last factorisation.
    rejected: bool,
    /// The same for the iteration before that one.
    rejected_before: bool,
}

/// The live instances (serialised, like every IPOPT solve in a process).
static INSTANCES: Mutex<Vec<Instance>> = Mutex::new(Vec::new());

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

/// Turns the skipping of predicted wrong-inertia factorisations on or off
/// for the solve that follows (see the module docs).
pub fn set_skip_unperturbed(on: bool) {
    SKIP.store(on, Ordering::Relaxed);
    LAST_PERTURBED.store(false, Ordering::Relaxed);
}

/// Called at the end of each IPOPT iteration with whether its step was
/// taken with a Hessian perturbation.
pub fn iteration_ended(perturbed: bool) {
    ITERATIONS.fetch_add(1, Ordering::Relaxed);
    LAST_PERTURBED.store(perturbed, Ordering::Relaxed);
}

/// Factorisations MUMPS has run in this process.
pub fn factorisations() -> u64 {
    FACTORISATIONS.load(Ordering::Relaxed)
}

/// Factorisations skipped as predicted wrong inertia in this process.
pub fn skipped_factorisations() -> u64 {
    SKIPPED.load(Ordering::Relaxed)
}

/// What the entry point does with one call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Action {
    /// Pass it on to MUMPS.
    Forward,
    /// Report wrong inertia without factorising.
    Skip,
    /// Run the skipped factorisation, then pass the call on.
    FactorFirst,
}

impl Instance {
    fn new(id: usize) -> Self {
        Instance { id, iteration: u64::MAX, pending: false, rejected: false, rejected_before: false }
    }

    /// What to do with a call of `job` made while IPOPT is in iteration
    /// `now` (the [`ITERATIONS`] count), with skipping `on` and the last
    /// iteration's step `perturbed` or not; updates the record.
    ///
    /// The first factorisation of an iteration is skipped when the
    /// iteration before took a perturbed step and IPOPT there rejected a
    /// factorisation that MUMPS ran. When the perturbed trial it starts
    /// with (a third of the last perturbation) passes at once, the need
    /// for one is falling, and the next iteration tries the matrix as it
    /// is again.
    fn decide(&mut self, job: i32, now: u64, on: bool, perturbed: bool) -> Action {
        match job {
            JOB_FACTOR => {
                let first = self.iteration != now;
                if first {
                    self.rejected_before = self.rejected && self.iteration.wrapping_add(1) == now;
                    self.rejected = false;
                } else if !self.pending {
                    self.rejected = true;
                }
                self.iteration = now;
                // A factorisation after a skipped one: IPOPT took the
                // report as wrong inertia and perturbed the matrix.
                self.pending = on && first && perturbed && self.rejected_before;
                if self.pending {
                    Action::Skip
                } else {
                    Action::Forward
                }
            }
            JOB_SOLVE if self.pending => {
                self.pending = false;
                Action::FactorFirst
            }
            _ => {
                if ANALYSIS_JOBS.contains(&job) {
                    *self = Instance::new(self.id);
                }
                Action::Forward
            }
        }
    }
}

/// Decides a call of `job` on the instance at `id` (see [`Instance::decide`]),
/// keeping the record of live instances.
fn action(id: usize, job: i32) -> Action {
    let mut live = INSTANCES.lock().unwrap_or_else(|e| e.into_inner());
    let at = live.iter().position(|i| i.id == id);
    if job == JOB_INIT || job == JOB_END {
        // A new instance may reuse a freed one's address.
        if let Some(at) = at {
            live.swap_remove(at);
        }
        return Action::Forward;
    }
    let at = at.unwrap_or_else(|| {
        live.push(Instance::new(id));
        live.len() - 1
    });
    let now = ITERATIONS.load(Ordering::Relaxed);
    live[at].decide(job, now, SKIP.load(Ordering::Relaxed), LAST_PERTURBED.load(Ordering::Relaxed))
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
    let job = unsafe { (*id).job };
    if ANALYSIS_JOBS.contains(&job) {
        let strategy = STRATEGY.load(Ordering::Relaxed);
        // SAFETY: as above.
        unsafe { (*id).icntl[11] = strategy };
        LAST_ANALYSIS.store(strategy, Ordering::Relaxed);
    }
    let Some(f) = next() else {
        // SAFETY: as above; `info` and `infog` are the instance's status.
        unsafe {
            (*id).info[0] = INFO_UNKNOWN_ERROR;
            (*id).infog[0] = INFO_UNKNOWN_ERROR;
        }
        return;
    };
    match action(id as usize, job) {
        Action::Forward => {
            if job == JOB_FACTOR {
                FACTORISATIONS.fetch_add(1, Ordering::Relaxed);
            }
            // SAFETY: the same pointer goes on to MUMPS, as the caller meant.
            unsafe { f(id) }
        }
        Action::Skip => {
            SKIPPED.fetch_add(1, Ordering::Relaxed);
            // SAFETY: as above (`n` was set for the analysis). INFOG(12),
            // the negative pivots, is set to the order: more than the
            // constraints IPOPT expects, which it reads as wrong inertia
            // (too few would mean a singular Jacobian to it).
            unsafe {
                (*id).info[0] = 0;
                (*id).infog[0] = 0;
                (*id).infog[11] = (*id).n;
            }
        }
        Action::FactorFirst => {
            FACTORISATIONS.fetch_add(1, Ordering::Relaxed);
            // SAFETY: as above; the instance still holds the matrix IPOPT
            // passed with the skipped call, so this is that factorisation.
            unsafe {
                (*id).job = JOB_FACTOR;
                f(id);
                (*id).job = JOB_SOLVE;
            }
            // SAFETY: as above; a failed factorisation is the solve's
            // error, as IPOPT reads it from INFO(1).
            if unsafe { (*id).info[0] } >= 0 {
                // SAFETY: as above.
                unsafe { f(id) }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_an_iteration_s_first_factorisation_after_a_rejected_one_is_skipped() {
        let mut inst = Instance::new(1);
        // Iteration 0: the first factorisation always runs; IPOPT rejects
        // it and the perturbed one, and accepts the third.
        assert_eq!(inst.decide(JOB_FACTOR, 0, true, false), Action::Forward);
        assert_eq!(inst.decide(JOB_FACTOR, 0, true, false), Action::Forward);
        assert_eq!(inst.decide(JOB_FACTOR, 0, true, false), Action::Forward);
        assert_eq!(inst.decide(JOB_SOLVE, 0, true, false), Action::Forward);
        // Iteration 1 (after a perturbed step with rejections): skipped;
        // IPOPT's perturbed trial runs, is rejected, and the next passes.
        assert_eq!(inst.decide(JOB_FACTOR, 1, true, true), Action::Skip);
        assert_eq!(inst.decide(JOB_FACTOR, 1, true, true), Action::Forward);
        assert_eq!(inst.decide(JOB_FACTOR, 1, true, true), Action::Forward);
        assert_eq!(inst.decide(JOB_SOLVE, 1, true, true), Action::Forward);
        // Iteration 2: skipped; the perturbed trial passes at once.
        assert_eq!(inst.decide(JOB_FACTOR, 2, true, true), Action::Skip);
        assert_eq!(inst.decide(JOB_FACTOR, 2, true, true), Action::Forward);
        assert_eq!(inst.decide(JOB_SOLVE, 2, true, true), Action::Forward);
        // Iteration 3: nothing MUMPS ran was rejected in iteration 2, so the
        // matrix as it is is tried again; it is rejected.
        assert_eq!(inst.decide(JOB_FACTOR, 3, true, true), Action::Forward);
        assert_eq!(inst.decide(JOB_FACTOR, 3, true, true), Action::Forward);
        assert_eq!(inst.decide(JOB_SOLVE, 3, true, true), Action::Forward);
        // Iteration 4: skipped, and IPOPT solves without refactorising (it
        // did not check the inertia): the skipped factorisation runs first,
        // once.
        assert_eq!(inst.decide(JOB_FACTOR, 4, true, true), Action::Skip);
        assert_eq!(inst.decide(JOB_SOLVE, 4, true, true), Action::FactorFirst);
        assert_eq!(inst.decide(JOB_SOLVE, 4, true, true), Action::Forward);
        // Iteration 5: nothing MUMPS ran was rejected in iteration 4: runs,
        // and is rejected. Iteration 6 follows an unperturbed step: runs.
        assert_eq!(inst.decide(JOB_FACTOR, 5, true, true), Action::Forward);
        assert_eq!(inst.decide(JOB_FACTOR, 5, true, true), Action::Forward);
        assert_eq!(inst.decide(JOB_FACTOR, 6, true, false), Action::Forward);
        // Nor when the iteration before was not this instance's last (the
        // restoration phase ran in between), nor with skipping off.
        assert_eq!(inst.decide(JOB_FACTOR, 6, true, false), Action::Forward);
        assert_eq!(inst.decide(JOB_FACTOR, 9, true, true), Action::Forward);
        assert_eq!(inst.decide(JOB_FACTOR, 9, true, true), Action::Forward);
        assert_eq!(inst.decide(JOB_FACTOR, 10, false, true), Action::Forward);
        // A new analysis forgets the iterations it saw.
        assert_eq!(inst.decide(1, 11, true, true), Action::Forward);
        assert_eq!(inst.iteration, u64::MAX);
    }
}
