//! Which jobs one run takes: `K/N`, given or read from a Slurm job array.

use super::StudyError;

/// Shard `k` of `n` (1-based): the jobs `j` with `j mod n = k − 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, 1 to `n`.
    pub k: usize,
    /// How many shards.
    pub n: usize,
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

fn shard_error(what: &str, value: &str, rule: &str) -> StudyError {
    StudyError::Shard {
        what: what.into(),
        value: value.into(),
        rule: rule.into(),
    }
}

impl Shard {
    /// Every job: shard 1 of 1.
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// Whether job `j` (0-based) is this shard's.
    pub fn takes(self, j: usize) -> bool {
        j % self.n == self.k - 1
    }

    /// Parses `K/N` with `1 ≤ K ≤ N`.
    ///
    /// ```
    /// use regionmap::study::Shard;
    /// assert_eq!(Shard::parse("2/3").unwrap(), Shard { k: 2, n: 3 });
    /// assert!(Shard::parse("0/3").is_err() && Shard::parse("4/3").is_err());
    /// ```
    pub fn parse(s: &str) -> Result<Shard, StudyError> {
        let rule = "must be K/N with whole numbers 1 ≤ K ≤ N (e.g. 2/3)";
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| shard_error("--shard", s, rule))?;
        let num = |v: &str| v.parse::<usize>().ok();
        match (num(k), num(n)) {
            (Some(k), Some(n)) if k >= 1 && k <= n => Ok(Shard { k, n }),
            _ => Err(shard_error("--shard", s, rule)),
        }
    }

    /// The shard of a Slurm array task, from `SLURM_ARRAY_TASK_ID` and
    /// `SLURM_ARRAY_TASK_COUNT` (or `SLURM_ARRAY_TASK_MIN`/`MAX`, and `STEP`); `None`
    /// outside an array. `var` looks a variable up (`std::env::var` in the binary).
    ///
    /// ```
    /// use regionmap::study::Shard;
    /// let env = |v: &str| match v {
    ///     "SLURM_ARRAY_TASK_ID" => Some("2".to_string()),
    ///     "SLURM_ARRAY_TASK_MIN" => Some("1".to_string()),
    ///     "SLURM_ARRAY_TASK_COUNT" => Some("3".to_string()),
    ///     _ => None,
    /// };
    /// assert_eq!(Shard::from_slurm(env).unwrap(), Some(Shard { k: 2, n: 3 }));
    /// ```
    pub fn from_slurm(var: impl Fn(&str) -> Option<String>) -> Result<Option<Shard>, StudyError> {
        let Some(id) = var("SLURM_ARRAY_TASK_ID") else {
            return Ok(None);
        };
        let get =
            |name: &str| -> Result<Option<usize>, StudyError> {
                match var(name) {
                    None => Ok(None),
                    Some(v) => v.trim().parse().map(Some).map_err(|_| {
                        shard_error(name, &v, "must be a whole number (set by Slurm)")
                    }),
                }
            };
        let id_n = get("SLURM_ARRAY_TASK_ID")?.expect("present");
        let min = get("SLURM_ARRAY_TASK_MIN")?;
        let max = get("SLURM_ARRAY_TASK_MAX")?;
        let step = get("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
        let count = match (get("SLURM_ARRAY_TASK_COUNT")?, min, max) {
            (Some(c), _, _) => c,
            (None, Some(lo), Some(hi)) if hi >= lo => (hi - lo) / step + 1,
            _ => {
                return Err(shard_error(
                    "SLURM_ARRAY_TASK_COUNT",
                    "",
                    "is not set, nor SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_MAX",
                ));
            }
        };
        let lo = min.unwrap_or(0);
        let offset = id_n.checked_sub(lo).filter(|d| d % step == 0);
        match offset.map(|d| d / step + 1) {
            Some(k) if k >= 1 && k <= count => Ok(Some(Shard { k, n: count })),
            _ => Err(shard_error(
                "SLURM_ARRAY_TASK_ID",
                &id,
                &format!(
                    "is not one of the {count} tasks of the array (from SLURM_ARRAY_TASK_MIN = {lo}, step {step})"
                ),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |v| {
            pairs
                .iter()
                .find(|(k, _)| *k == v)
                .map(|(_, x)| x.to_string())
        }
    }

    #[test]
    fn every_job_is_in_exactly_one_shard() {
        for n in 1..6 {
            for j in 0..20 {
                let owners = (1..=n).filter(|&k| Shard { k, n }.takes(j)).count();
                assert_eq!(owners, 1, "job {j}, {n} shards");
            }
        }
    }

    #[test]
    fn slurm_arrays_from_zero_from_one_and_with_a_step() {
        let a = [
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "2"),
        ];
        assert_eq!(
            Shard::from_slurm(env(&a)).unwrap(),
            Some(Shard { k: 1, n: 3 })
        );
        let b = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert_eq!(
            Shard::from_slurm(env(&b)).unwrap(),
            Some(Shard { k: 3, n: 3 })
        );
        let c = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "9"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "5"),
        ];
        assert_eq!(
            Shard::from_slurm(env(&c)).unwrap(),
            Some(Shard { k: 3, n: 5 })
        );
        assert_eq!(Shard::from_slurm(env(&[])).unwrap(), None);
        let bad = [
            ("SLURM_ARRAY_TASK_ID", "x"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert!(Shard::from_slurm(env(&bad)).is_err());
        let outside = [
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert!(Shard::from_slurm(env(&outside)).is_err());
    }
}
