//! Work budgets, in integrator steps (not seconds, so that every answer is the same on
//! every machine and at every thread count):
//!
//! - per piece of work on one thread ([`with_budget`]; one target's solve in a sweep and
//!   in `solve` alike);
//! - per process ([`set_process_budget`]; the binary's single-target commands), shared by
//!   all threads. The total work of a computation is the same at every thread count, so
//!   whether it fits is too; a caller checks [`process_budget_exhausted`] and then reports
//!   the budget instead of the answer.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

thread_local! {
    /// Steps left on this thread (`u64::MAX`: no budget).
    static LEFT: Cell<u64> = const { Cell::new(u64::MAX) };
    /// Steps taken from the process budget and not yet used.
    static PREPAID: Cell<u64> = const { Cell::new(0) };
}

/// Steps left to the process (`u64::MAX`: no budget).
static PROCESS_LEFT: AtomicU64 = AtomicU64::new(u64::MAX);
static PROCESS_OUT: AtomicBool = AtomicBool::new(false);
/// Steps a thread takes from the process budget at a time.
const BATCH: u64 = 1024;

/// Runs `f` with at most `steps` integrator steps on this thread (nested budgets take the
/// smaller); an integration that would exceed it fails with
/// [`super::IntegrationError::BudgetExhausted`].
///
/// ```
/// use regionmap::{control::Relay, integrate, model::Arm};
/// let arm = Arm::paper();
/// let u = Relay::new([2.0, 1.0], [1, 1], [vec![1.0], vec![0.9, 1.9]], 2.0).unwrap();
/// let r = integrate::with_budget(3, || integrate::final_state(&arm, [0.0; 4], &u, integrate::DEFAULT_TOL));
/// assert!(matches!(r, Err(integrate::IntegrationError::BudgetExhausted { .. })));
/// assert!(integrate::final_state(&arm, [0.0; 4], &u, integrate::DEFAULT_TOL).is_ok());
/// ```
pub fn with_budget<R>(steps: u64, f: impl FnOnce() -> R) -> R {
    let outer = LEFT.with(Cell::get);
    let inner = outer.min(steps);
    LEFT.with(|l| l.set(inner));
    let r = f();
    let used = inner - LEFT.with(Cell::get);
    LEFT.with(|l| {
        l.set(if outer == u64::MAX {
            u64::MAX
        } else {
            outer - used
        })
    });
    r
}

/// Gives the whole process at most `steps` integrator steps from now on (all threads).
pub fn set_process_budget(steps: u64) {
    PROCESS_OUT.store(false, Ordering::Relaxed);
    PROCESS_LEFT.store(steps, Ordering::Relaxed);
}

/// Whether the process budget ran out (some integration was refused a step).
pub fn process_budget_exhausted() -> bool {
    PROCESS_OUT.load(Ordering::Relaxed)
}

/// Takes one step from the process budget.
fn charge_process() -> bool {
    PREPAID.with(|p| {
        let have = p.get();
        if have > 0 {
            p.set(have - 1);
            return true;
        }
        let got = PROCESS_LEFT
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |v| {
                (v != u64::MAX).then(|| v.saturating_sub(BATCH))
            })
            .map_or(u64::MAX, |v| v.min(BATCH));
        match got {
            u64::MAX => true,
            0 => {
                PROCESS_OUT.store(true, Ordering::Relaxed);
                false
            }
            n => {
                p.set(n - 1);
                true
            }
        }
    })
}

/// Takes one step from the budgets; false when one has none left.
#[inline]
pub(crate) fn charge() -> bool {
    let local = LEFT.with(|l| {
        let v = l.get();
        if v == 0 {
            false
        } else {
            if v != u64::MAX {
                l.set(v - 1);
            }
            true
        }
    });
    local && charge_process()
}

/// Steps left on this thread's budget (`u64::MAX`: none set).
pub fn budget_left() -> u64 {
    LEFT.with(Cell::get)
}
