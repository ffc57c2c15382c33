//! Contact history store: per candidate pair, the tangential springs of its feature
//! contacts, keyed by feature pair. Pairs are kept sorted, so a broad-phase rebuild
//! carries every history over by a merge of the old and new sorted pair lists (the same
//! scheme the GPU backend uses with sorted pair keys).

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The tangential spring of one feature contact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HistoryEntry {
    /// Feature-pair key ([`crate::feature_key`]).
    pub key: u64,
    /// Tangential displacement ξ (m).
    pub tangential: DVec3,
}

/// Candidate pairs (sorted) with the histories of their contacts.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PairHistory<P> {
    /// Candidate pairs, strictly increasing.
    pub pairs: Vec<P>,
    /// Per pair, `[start, len]` into `entries`.
    pub ranges: Vec<[u32; 2]>,
    /// Histories, pair by pair, each pair's sorted by key.
    pub entries: Vec<HistoryEntry>,
}

impl<P: Ord + Copy> PairHistory<P> {
    /// Replaces the pair list by `new_pairs` (sorted, unique), keeping the histories of
    /// pairs present in both lists and dropping the others.
    pub fn rebuild(&mut self, new_pairs: Vec<P>) {
        let mut ranges = Vec::with_capacity(new_pairs.len());
        let mut entries = Vec::with_capacity(self.entries.len());
        for k in matching_pairs(&self.pairs, &new_pairs) {
            let start = entries.len() as u32;
            if let Some(k) = k {
                entries.extend_from_slice(self.history(k));
            }
            ranges.push([start, entries.len() as u32 - start]);
        }
        self.pairs = new_pairs;
        self.ranges = ranges;
        self.entries = entries;
    }

    /// The histories of pair `index`.
    pub fn history(&self, index: usize) -> &[HistoryEntry] {
        let [s, l] = self.ranges[index];
        &self.entries[s as usize..(s + l) as usize]
    }

    /// Number of live feature contacts.
    pub fn contact_count(&self) -> usize {
        self.entries.len()
    }
}

/// For each pair of `new_pairs` (sorted), its index in `old_pairs` (sorted) if there: the
/// merge that carries per-pair data over a pair-list rebuild (histories here, the narrow
/// phase's caches in the engine).
pub fn matching_pairs<'a, P: Ord>(
    old_pairs: &'a [P],
    new_pairs: &'a [P],
) -> impl Iterator<Item = Option<usize>> + 'a {
    let mut k = 0usize;
    new_pairs.iter().map(move |p| {
        while k < old_pairs.len() && old_pairs[k] < *p {
            k += 1;
        }
        (k < old_pairs.len() && old_pairs[k] == *p).then_some(k)
    })
}

/// The stored tangential displacement for `key` in one pair's sorted history (zero for a
/// new contact).
#[inline]
pub fn lookup(history: &[HistoryEntry], key: u64) -> DVec3 {
    match history.binary_search_by_key(&key, |e| e.key) {
        Ok(i) => history[i].tangential,
        Err(_) => DVec3::ZERO,
    }
}
