//! Which cells a process runs: shard I of N holds the cells k with k mod N = I.
//!
//! The shard comes from `--shard I/N`, else from a Slurm job array (`SLURM_ARRAY_TASK_ID` less
//! `SLURM_ARRAY_TASK_MIN`, of `SLURM_ARRAY_TASK_COUNT`), else from a Kubernetes indexed job
//! (`JOB_COMPLETION_INDEX`, with the count given), else it is 0/1: every cell.

use crate::StudyError;
use std::fmt;

/// Shard `index` of `count`: the cells k with k mod count = index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// I, 0 ≤ I < N.
    pub index: usize,
    /// N ≥ 1.
    pub count: usize,
}

/// Where a shard came from (named in errors and in the JSONL provenance).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardSource {
    /// `--shard I/N`.
    Flag,
    /// A Slurm job array.
    Slurm,
    /// A Kubernetes indexed job.
    Kubernetes,
    /// Nothing given: one shard of everything.
    Whole,
}

impl ShardSource {
    /// The source as named in errors and the provenance.
    pub fn name(self) -> &'static str {
        match self {
            Self::Flag => "--shard",
            Self::Slurm => "SLURM_ARRAY_TASK_ID",
            Self::Kubernetes => "JOB_COMPLETION_INDEX",
            Self::Whole => "whole",
        }
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// Every cell.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// A checked shard, or an error naming `source`.
    pub fn new(index: usize, count: usize, source: ShardSource) -> Result<Self, StudyError> {
        let error = |reason: String| StudyError::Shard { source_name: source.name().into(), reason };
        if count == 0 {
            return Err(error("the shard count must be ≥ 1 (got 0)".into()));
        }
        if index >= count {
            return Err(error(format!("shard {index} of {count}: the index must be < {count}")));
        }
        Ok(Self { index, count })
    }

    /// Parses `I/N`.
    pub fn parse(text: &str) -> Result<Self, StudyError> {
        let error = |reason: String| StudyError::Shard { source_name: ShardSource::Flag.name().into(), reason };
        let (index, count) =
            text.split_once('/').ok_or_else(|| error(format!("expected I/N, e.g. 0/3 (got {text:?})")))?;
        let number = |s: &str| s.trim().parse::<usize>().map_err(|_| error(format!("{s:?} is not a whole number ≥ 0")));
        Self::new(number(index)?, number(count)?, ShardSource::Flag)
    }

    /// The shard from the flag, else the environment (`var` looks a variable up), else
    /// [`Shard::WHOLE`]; `count` is the shard count of a Kubernetes indexed job.
    pub fn resolve(
        flag: Option<&str>,
        count: Option<usize>,
        var: impl Fn(&str) -> Option<String>,
    ) -> Result<(Self, ShardSource), StudyError> {
        if let Some(text) = flag {
            if count.is_some() {
                return Err(StudyError::Shard {
                    source_name: "--shard-count".into(),
                    reason: "given with --shard I/N, which names the count itself".into(),
                });
            }
            return Ok((Self::parse(text)?, ShardSource::Flag));
        }
        let number = |name: &str| -> Result<Option<usize>, StudyError> {
            var(name)
                .map(|v| {
                    v.trim().parse::<usize>().map_err(|_| StudyError::Shard {
                        source_name: name.into(),
                        reason: format!("{v:?} is not a whole number ≥ 0"),
                    })
                })
                .transpose()
        };
        if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
            // An array `--array=MIN-MAX:STEP`: task IDs MIN, MIN + STEP, …; shard (ID − MIN)/STEP
            // of SLURM_ARRAY_TASK_COUNT (or (MAX − MIN)/STEP + 1).
            let error = |reason: String| StudyError::Shard { source_name: "SLURM_ARRAY_TASK_ID".into(), reason };
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = number("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
            if step == 0 {
                return Err(StudyError::Shard { source_name: "SLURM_ARRAY_TASK_STEP".into(), reason: "is 0".into() });
            }
            let offset =
                id.checked_sub(min).ok_or_else(|| error(format!("{id} is below SLURM_ARRAY_TASK_MIN = {min}")))?;
            if offset % step != 0 {
                return Err(error(format!("{id} is not MIN + k·STEP ({min} + k·{step})")));
            }
            let count = match (number("SLURM_ARRAY_TASK_COUNT")?, number("SLURM_ARRAY_TASK_MAX")?) {
                (Some(count), _) => count,
                (None, Some(max)) if max >= min => ((max - min) / step)
                    .checked_add(1)
                    .ok_or_else(|| error(format!("an array of SLURM_ARRAY_TASK_MAX = {max} tasks is too large")))?,
                _ => return Err(error("set, but neither SLURM_ARRAY_TASK_COUNT nor SLURM_ARRAY_TASK_MAX is".into())),
            };
            return Ok((Self::new(offset / step, count, ShardSource::Slurm)?, ShardSource::Slurm));
        }
        if let Some(index) = number("JOB_COMPLETION_INDEX")? {
            let count = count.ok_or_else(|| StudyError::Shard {
                source_name: "JOB_COMPLETION_INDEX".into(),
                reason: "set, but the shard count is not given (--shard-count N)".into(),
            })?;
            return Ok((Self::new(index, count, ShardSource::Kubernetes)?, ShardSource::Kubernetes));
        }
        if count.is_some() {
            return Err(StudyError::Shard {
                source_name: "--shard-count".into(),
                reason: "given, but no shard index: JOB_COMPLETION_INDEX is not set (give --shard I/N instead)".into(),
            });
        }
        Ok((Self::WHOLE, ShardSource::Whole))
    }

    /// Whether cell `index` belongs to this shard.
    pub fn holds(&self, index: usize) -> bool {
        index % self.count == self.index
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slurm_steps_and_offsets_and_a_lone_shard_count() {
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "14"),
            ("SLURM_ARRAY_TASK_MIN", "10"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_MAX", "16"),
        ];
        let (shard, _) = Shard::resolve(None, None, env(&stepped)).unwrap();
        assert_eq!((shard.index, shard.count), (2, 4));
        let off = [
            ("SLURM_ARRAY_TASK_ID", "13"),
            ("SLURM_ARRAY_TASK_MIN", "10"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert!(Shard::resolve(None, None, env(&off)).unwrap_err().to_string().contains("MIN + k·STEP"));
        let err = Shard::resolve(None, Some(4), env(&[])).unwrap_err().to_string();
        assert!(err.starts_with("--shard-count") && err.contains("no shard index"), "{err}");
        assert!(Shard::resolve(Some("0/2"), Some(4), env(&[])).is_err());
    }

    fn env<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| pairs.iter().find(|(k, _)| *k == name).map(|(_, v)| v.to_string())
    }

    #[test]
    fn shards_come_from_the_flag_then_slurm_then_kubernetes() {
        let slurm = [("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "3")];
        assert_eq!(
            Shard::resolve(Some("1/4"), None, env(&slurm)).unwrap(),
            (Shard { index: 1, count: 4 }, ShardSource::Flag)
        );
        assert_eq!(
            Shard::resolve(None, None, env(&slurm)).unwrap(),
            (Shard { index: 2, count: 3 }, ShardSource::Slurm)
        );
        let k8s = [("JOB_COMPLETION_INDEX", "4")];
        assert_eq!(Shard::resolve(None, Some(5), env(&k8s)).unwrap().0, Shard { index: 4, count: 5 });
        assert!(Shard::resolve(None, None, env(&k8s)).unwrap_err().to_string().contains("--shard-count"));
        assert_eq!(Shard::resolve(None, None, env(&[])).unwrap(), (Shard::WHOLE, ShardSource::Whole));
    }

    #[test]
    fn bad_shards_are_refused_by_source() {
        let text = |s: &str| Shard::parse(s).unwrap_err().to_string();
        assert_eq!(text("3/3"), "--shard: shard 3 of 3: the index must be < 3");
        assert_eq!(text("0/0"), "--shard: the shard count must be ≥ 1 (got 0)");
        assert!(text("1").contains("expected I/N"));
        assert!(text("a/2").contains("\"a\" is not a whole number"));
        let slurm = [("SLURM_ARRAY_TASK_ID", "x")];
        assert!(Shard::resolve(None, None, env(&slurm)).unwrap_err().to_string().starts_with("SLURM_ARRAY_TASK_ID:"));
        let holds: Vec<usize> = (0..10).filter(|&k| Shard { index: 1, count: 3 }.holds(k)).collect();
        assert_eq!(holds, [1, 4, 7]);
    }
}
