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

use rayon::prelude::*;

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

/// `f` over `items` in parallel, with the outcome of a loop that runs them one after
/// another on this thread's budget and stops at the first error. Each runs on what this
/// thread has left when they start; where all succeed within that in all, they are that
/// loop's results (an integration's outcome depends on its budget only where it runs
/// out), and what they used is charged here. Otherwise they are run again one after
/// another, so that the error is the one the loop meets first, the budget's included.
/// While they run, this thread has no budget of its own: what it takes up meanwhile
/// (rayon's work stealing) sets its own. `f` must not wait on rayon itself.
pub(crate) fn par_try_map<T, R, E>(
    items: &[T],
    f: impl Fn(&T) -> Result<R, E> + Sync,
) -> Result<Vec<R>, E>
where
    T: Sync,
    R: Send,
    E: Send,
{
    if items.len() < 2 {
        return items.iter().map(&f).collect();
    }
    let left = LEFT.with(|l| l.replace(u64::MAX));
    let runs: Vec<(Result<R, E>, u64)> = items
        .par_iter()
        .map(|x| {
            let outer = LEFT.with(|l| l.replace(left));
            let r = f(x);
            let used = left - LEFT.with(|l| l.replace(outer));
            (r, used)
        })
        .collect();
    let used = runs.iter().fold(0u64, |s, r| s.saturating_add(r.1));
    if runs.iter().all(|r| r.0.is_ok()) && (left == u64::MAX || used <= left) {
        LEFT.with(|l| l.set(if left == u64::MAX { left } else { left - used }));
        return runs.into_iter().map(|r| r.0).collect();
    }
    LEFT.with(|l| l.set(left));
    items.iter().map(&f).collect()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Relay;
    use crate::integrate::{DEFAULT_TOL, IntegrationError, final_state};
    use crate::model::Arm;

    fn relays() -> Vec<Relay> {
        (0..6)
            .map(|k| {
                let t = 2.0 + 0.1 * k as f64;
                Relay::new(
                    [2.0, 1.0],
                    [1, 1],
                    [vec![0.5 * t], vec![0.45 * t, 0.9 * t]],
                    t,
                )
                .unwrap()
            })
            .collect()
    }

    /// Steps each relay takes, one after another, on an unlimited budget.
    fn steps_of(arm: &Arm, us: &[Relay]) -> Vec<u64> {
        us.iter()
            .map(|u| {
                with_budget(u64::MAX - 1, || {
                    let before = budget_left();
                    final_state(arm, [0.0; 4], u, DEFAULT_TOL).unwrap();
                    before - budget_left()
                })
            })
            .collect()
    }

    #[test]
    fn parallel_runs_charge_and_fail_as_a_loop_does() {
        let (arm, us) = (Arm::paper(), relays());
        let steps = steps_of(&arm, &us);
        let total: u64 = steps.iter().sum();
        let run = |u: &Relay| final_state(&arm, [0.0; 4], u, DEFAULT_TOL);
        let sequential = |budget: u64| {
            with_budget(budget, || {
                let r: Result<Vec<_>, IntegrationError> = us.iter().map(run).collect();
                (r, budget_left())
            })
        };
        let parallel = |budget: u64| {
            with_budget(budget, || {
                let r = par_try_map(&us, |u| run(u));
                (r, budget_left())
            })
        };
        // Enough for all, exactly enough, and short by one step of the last, of the
        // third, and of the first.
        let short = |k: usize| steps[..=k].iter().sum::<u64>() - 1;
        for budget in [total + 1000, total, short(5), short(2), short(0)] {
            let (a, b) = (sequential(budget), parallel(budget));
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "budget {budget}");
        }
        // Within the budget, what is left is what the loop leaves.
        assert_eq!(parallel(total + 1000).1, 1000);
        assert!(matches!(
            parallel(short(2)).0,
            Err(IntegrationError::BudgetExhausted { .. })
        ));
    }

    #[test]
    fn each_runs_on_what_was_left_whichever_thread_runs_it() {
        let (arm, us) = (Arm::paper(), relays());
        let first: u64 = steps_of(&arm, &us)[..3].iter().sum();
        let budget = 1_000_000;
        let seen = with_budget(budget, || {
            us[..3]
                .iter()
                .try_for_each(|u| final_state(&arm, [0.0; 4], u, DEFAULT_TOL).map(drop))
                .unwrap();
            par_try_map(&us, |_| Ok::<u64, IntegrationError>(budget_left())).unwrap()
        });
        assert!(seen.iter().all(|&s| s == budget - first), "{seen:?}");
    }
}
