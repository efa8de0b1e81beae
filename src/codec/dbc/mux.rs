//! Multiplexing: which signals a payload carries depends on the raw value of a multiplexor
//! (selector) signal. Simple multiplexing (`M` / `m<n>`) and extended multiplexing
//! (`SG_MUL_VAL_` ranges, nested `m<n>M` selectors) compile to the same [`MuxCondition`].
//!
//! Resolution follows cantools (the reference users trust):
//! * one multiplexor in the message: a signal marked `m<n>` is present when the selector's raw
//!   value is `n` or lies in one of its `SG_MUL_VAL_` ranges for that selector;
//! * several multiplexors: a signal's selector and values come only from its `SG_MUL_VAL_`
//!   line; an `m<n>` signal without one is always present (a warning says so).
//!
//! A negative raw selector value (signed selector) never matches: DBC values are unsigned.

/// Largest number of signals one message may have: the presence set is a fixed bitset.
pub const MAX_SIGNALS: usize = 512;

/// A signal is present iff its selector is present and the selector's raw value lies in one of
/// the inclusive ranges.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MuxCondition {
    pub(crate) selector: usize,
    pub(crate) ranges: Vec<(u64, u64)>,
}

impl MuxCondition {
    /// Index of the selector signal in its message.
    pub fn selector(&self) -> usize {
        self.selector
    }

    /// Inclusive raw-value ranges that select the signal.
    pub fn ranges(&self) -> &[(u64, u64)] {
        &self.ranges
    }

    /// True if a selector raw value (sign-extended if the selector is signed) selects it.
    #[inline]
    pub fn selects(&self, raw: i64) -> bool {
        raw >= 0 && self.ranges.iter().any(|&(lo, hi)| (lo..=hi).contains(&(raw as u64)))
    }
}

/// Which signals of a message are present: a fixed bitset of [`MAX_SIGNALS`] bits, so that
/// decoding reports it without allocating.
#[derive(Clone, Copy, PartialEq, Eq, Default)]
pub struct SignalSet([u64; MAX_SIGNALS / 64]);

impl SignalSet {
    /// No signal.
    pub const fn empty() -> Self {
        Self([0; MAX_SIGNALS / 64])
    }

    /// Signals `0..n` (n ≤ MAX_SIGNALS).
    pub fn first(n: usize) -> Self {
        let mut s = Self::empty();
        let n = n.min(MAX_SIGNALS);
        for (w, word) in s.0.iter_mut().enumerate() {
            let lo = w * 64;
            if n >= lo + 64 {
                *word = u64::MAX;
            } else if n > lo {
                *word = (1u64 << (n - lo)) - 1;
            }
        }
        s
    }

    /// Is signal `i` present?
    #[inline]
    pub fn contains(&self, i: usize) -> bool {
        i < MAX_SIGNALS && self.0[i / 64] >> (i % 64) & 1 == 1
    }

    /// Mark signal `i` present (ignored beyond MAX_SIGNALS).
    #[inline]
    pub fn insert(&mut self, i: usize) {
        if i < MAX_SIGNALS {
            self.0[i / 64] |= 1 << (i % 64);
        }
    }

    /// Mark signal `i` absent.
    #[inline]
    pub fn remove(&mut self, i: usize) {
        if i < MAX_SIGNALS {
            self.0[i / 64] &= !(1 << (i % 64));
        }
    }

    /// Remove and return the lowest present signal.
    #[inline]
    pub fn pop_first(&mut self) -> Option<usize> {
        for (w, word) in self.0.iter_mut().enumerate() {
            if *word != 0 {
                let b = word.trailing_zeros() as usize;
                *word &= *word - 1;
                return Some(w * 64 + b);
            }
        }
        None
    }

    /// Number of present signals.
    pub fn len(&self) -> usize {
        self.0.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// True if no signal is present.
    pub fn is_empty(&self) -> bool {
        self.0.iter().all(|&w| w == 0)
    }

    /// Indices of present signals, ascending.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        self.0.iter().enumerate().flat_map(|(w, &word)| {
            let mut bits = word;
            std::iter::from_fn(move || {
                if bits == 0 {
                    return None;
                }
                let b = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                Some(w * 64 + b)
            })
        })
    }
}

impl std::fmt::Debug for SignalSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_set().entries(self.iter()).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn condition_ranges_are_inclusive_and_negatives_never_match() {
        let c = MuxCondition { selector: 0, ranges: vec![(1, 1), (5, 9)] };
        assert!(c.selects(1) && c.selects(5) && c.selects(9));
        assert!(!c.selects(0) && !c.selects(4) && !c.selects(10) && !c.selects(-1));
    }

    #[test]
    fn signal_set_operations() {
        let mut s = SignalSet::first(70);
        assert_eq!(s.len(), 70);
        assert!(s.contains(69) && !s.contains(70));
        s.remove(3);
        s.insert(511);
        s.insert(600);
        assert!(!s.contains(3) && s.contains(511) && !s.contains(600));
        assert_eq!(
            s.iter().filter(|&i| i > 60).collect::<Vec<_>>(),
            vec![61, 62, 63, 64, 65, 66, 67, 68, 69, 511]
        );
        assert!(SignalSet::empty().is_empty());
        let mut p = s;
        let popped: Vec<_> = std::iter::from_fn(|| p.pop_first()).collect();
        assert_eq!(popped, s.iter().collect::<Vec<_>>());
        assert!(p.is_empty());
        assert_eq!(SignalSet::first(512).len(), 512);
    }
}
