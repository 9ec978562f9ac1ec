//! `--shard K/N`: a deterministic partition of an experiment's runs.

use std::fmt;
use std::str::FromStr;

use crate::error::SweepError;

/// Shard `index` of `count` (1-based: `1/3`, `2/3`, `3/3`) takes the runs `r` with
/// `r % count == index − 1`: round-robin, so that every shard gets a share of every region of
/// the parameter space (and of its slow runs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based index, in `1..=count`.
    pub index: u64,
    /// Number of shards, >= 1.
    pub count: u64,
}

/// Most shards.
pub const MAX_SHARDS: u64 = 1_000_000;

impl Shard {
    /// The whole experiment: shard 1 of 1.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Whether run `run` belongs to this shard.
    pub fn contains(self, run: u64) -> bool {
        run % self.count == self.index - 1
    }

    /// The runs of this shard among `0..runs`, in order.
    pub fn runs(self, runs: u64) -> impl Iterator<Item = u64> {
        (self.index - 1..runs).step_by(self.count as usize)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = SweepError;

    fn from_str(s: &str) -> Result<Shard, SweepError> {
        let bad = |message: String| SweepError::Shard { value: s.to_owned(), message };
        let Some((k, n)) = s.split_once('/') else {
            return Err(bad("expected K/N, e.g. 2/3 for the second of three shards".into()));
        };
        let parse = |t: &str, what: &str| {
            t.trim().parse::<u64>().map_err(|_| bad(format!("{what} `{}` is not a whole number", t.trim())))
        };
        let (index, count) = (parse(k, "K")?, parse(n, "N")?);
        if !(1..=MAX_SHARDS).contains(&count) {
            return Err(bad(format!("N must be in 1..={MAX_SHARDS}")));
        }
        if !(1..=count).contains(&index) {
            return Err(bad(format!("K must be in 1..={count} (shards are numbered from 1)")));
        }
        Ok(Shard { index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_runs() {
        let shards: Vec<Shard> = (1..=3).map(|k| format!("{k}/3").parse().unwrap()).collect();
        for run in 0..100 {
            assert_eq!(shards.iter().filter(|s| s.contains(run)).count(), 1);
        }
        assert_eq!(shards[1].runs(8).collect::<Vec<_>>(), [1, 4, 7]);
        assert_eq!(Shard::ALL.runs(3).collect::<Vec<_>>(), [0, 1, 2]);
    }

    #[test]
    fn bad_shards_say_what_is_allowed() {
        let msg = |s: &str| s.parse::<Shard>().unwrap_err().to_string();
        assert_eq!(msg("4/3"), "--shard 4/3: K must be in 1..=3 (shards are numbered from 1)");
        assert_eq!(msg("0/3"), "--shard 0/3: K must be in 1..=3 (shards are numbered from 1)");
        assert!(msg("1/0").contains("N must be in 1..="));
        assert!(msg("3").contains("expected K/N"));
        assert!(msg("a/3").contains("`a` is not a whole number"));
    }
}
