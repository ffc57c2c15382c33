//! Fragments: connected components of the bonded elements over unbroken face bonds.
//!
//! **Incremental update.** Union-find cannot delete an edge, and a break can only *split*
//! the fragment that held the bond, never merge two. So the tracker keeps a label per
//! element (the smallest element id of its fragment) and, when faces break, marks only
//! the fragments that held them dirty; a query rebuilds each dirty fragment by union-find
//! over its own unbroken internal faces. Many breaks between two queries (a whole step or
//! sample interval) cost one rebuild of each touched fragment, O(n_f α(n_f)), and the
//! untouched fragments cost nothing.
//!
//! **Sieve size.** The second-largest side of the fragment's oriented bounding box (see
//! [`crate::obb`]), computed from the current world positions of its element vertices and
//! the normals of its surface faces (element faces without an unbroken bond).
//!
//! **Invariant:** fragment ids are the smallest element id in the fragment, so the same
//! break history gives the same ids and the same order.

use std::collections::{BTreeMap, BTreeSet};

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::bonds::{BondSet, NO_FACE};
use crate::error::{FractureError, Result};
use crate::obb::box_extents;

/// One fragment.
#[derive(Debug, Clone, PartialEq)]
pub struct Fragment {
    /// Smallest element id in the fragment.
    pub id: u32,
    /// Element ids, ascending.
    pub elements: Vec<u32>,
    /// Mass, kg.
    pub mass_kg: f64,
}

/// A fragment's size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FragmentSize {
    /// Fragment id.
    pub id: u32,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Number of elements.
    pub element_count: usize,
    /// Oriented-bounding-box sides, descending, m.
    pub box_extents_m: [f64; 3],
    /// Sieve size: the second-largest box side, m.
    pub sieve_size_m: f64,
}

/// One point of a fragment size distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PsdPoint {
    /// Sieve size, m.
    pub size_m: f64,
    /// Mass fraction of fragments with sieve size ≤ `size_m`.
    pub passing_mass_fraction: f64,
}

/// Tracks the fragments of the bonded rocks of a [`BondSet`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FragmentTracker {
    label: Vec<u32>,
    groups: BTreeMap<u32, Vec<u32>>,
    dirty: BTreeSet<u32>,
    masses_kg: Vec<f64>,
}

struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n as u32).collect(),
        }
    }
    fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let p = self.parent[x as usize];
            self.parent[x as usize] = self.parent[p as usize];
            x = p;
        }
        x
    }
    /// Union by smaller root, so every root is its component's smallest index.
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.parent[hi as usize] = lo;
        }
    }
}

/// Components of `members` (sorted element ids) over unbroken bonds inside the set,
/// each sorted, keyed by its smallest element.
fn components(bonds: &BondSet, members: &[u32]) -> BTreeMap<u32, Vec<u32>> {
    let mut uf = UnionFind::new(members.len());
    for (i, &e) in members.iter().enumerate() {
        for f in bonds.element_faces(e as usize) {
            if f == NO_FACE || bonds.is_face_broken(f as usize) {
                continue;
            }
            let [a, b] = bonds.faces()[f as usize].elements;
            let other = if a == e { b } else { a };
            if let Ok(j) = members.binary_search(&other) {
                uf.union(i as u32, j as u32);
            }
        }
    }
    let mut out: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    for (i, &e) in members.iter().enumerate() {
        // Roots are the smallest local index, and members are sorted: root ↔ smallest id.
        let root = members[uf.find(i as u32) as usize];
        out.entry(root).or_default().push(e);
    }
    out
}

fn check_len(name: &'static str, expected: usize, got: usize) -> Result<()> {
    if got < expected {
        return Err(FractureError::StateLength {
            name,
            expected,
            got,
        });
    }
    Ok(())
}

impl FragmentTracker {
    /// Components of every bonded rock's elements; `masses_kg` per global element.
    pub fn new(bonds: &BondSet, masses_kg: &[f64]) -> Result<Self> {
        let n = bonds.element_count();
        check_len("masses_kg", n, masses_kg.len())?;
        let members: Vec<u32> = (0..n as u32)
            .filter(|&e| bonds.element_in_rock(e as usize))
            .collect();
        let groups = components(bonds, &members);
        let mut label = vec![u32::MAX; n];
        for (&id, elems) in &groups {
            for &e in elems {
                label[e as usize] = id;
            }
        }
        Ok(Self {
            label,
            groups,
            dirty: BTreeSet::new(),
            masses_kg: masses_kg[..n].to_vec(),
        })
    }

    /// Takes in the elements of rocks added to `bonds` since the tracker was built (see
    /// [`BondSet::add_rocks`]), each rock's elements as new fragments; `masses_kg` per
    /// global element.
    pub fn add_new_elements(&mut self, bonds: &BondSet, masses_kg: &[f64]) -> Result<()> {
        let n = bonds.element_count();
        check_len("masses_kg", n, masses_kg.len())?;
        let old = self.label.len();
        self.label.resize(n, u32::MAX);
        self.masses_kg.resize(n, 0.0);
        self.masses_kg[old..n].copy_from_slice(&masses_kg[old..n]);
        let members: Vec<u32> = (0..n as u32)
            .filter(|&e| bonds.element_in_rock(e as usize) && self.label[e as usize] == u32::MAX)
            .collect();
        for (id, elems) in components(bonds, &members) {
            for &e in &elems {
                self.label[e as usize] = id;
            }
            self.groups.insert(id, elems);
        }
        Ok(())
    }

    /// Records broken faces (from [`crate::BondStepReport::broken_faces`]); the fragments
    /// that held them are rebuilt at the next query.
    pub fn on_faces_broken(&mut self, bonds: &BondSet, faces: &[u32]) {
        for &f in faces {
            if let Some(face) = bonds.faces().get(f as usize) {
                let l = self.label[face.elements[0] as usize];
                if l != u32::MAX {
                    self.dirty.insert(l);
                }
            }
        }
    }

    /// Rebuilds the dirty fragments.
    pub fn refresh(&mut self, bonds: &BondSet) {
        for id in std::mem::take(&mut self.dirty) {
            let Some(members) = self.groups.remove(&id) else {
                continue;
            };
            for (new_id, elems) in components(bonds, &members) {
                for &e in &elems {
                    self.label[e as usize] = new_id;
                }
                self.groups.insert(new_id, elems);
            }
        }
    }

    /// Number of fragments.
    pub fn fragment_count(&mut self, bonds: &BondSet) -> usize {
        self.refresh(bonds);
        self.groups.len()
    }

    /// Fragment id of an element (`None` for an element of no rock or out of range).
    pub fn fragment_of(&mut self, bonds: &BondSet, element: u32) -> Option<u32> {
        self.refresh(bonds);
        self.label
            .get(element as usize)
            .copied()
            .filter(|&l| l != u32::MAX)
    }

    /// All fragments, by ascending id.
    pub fn fragments(&mut self, bonds: &BondSet) -> Vec<Fragment> {
        self.refresh(bonds);
        self.groups
            .iter()
            .map(|(&id, elems)| Fragment {
                id,
                elements: elems.clone(),
                mass_kg: elems.iter().map(|&e| self.masses_kg[e as usize]).sum(),
            })
            .collect()
    }

    /// Mass, box and sieve size of every fragment at the current element poses (world
    /// frame, indexed by global element id), by ascending id.
    pub fn sizes(
        &mut self,
        bonds: &BondSet,
        positions_m: &[DVec3],
        orientations: &[DQuat],
    ) -> Result<Vec<FragmentSize>> {
        let n = bonds.element_count();
        check_len("positions_m", n, positions_m.len())?;
        check_len("orientations", n, orientations.len())?;
        self.refresh(bonds);
        let mut out = Vec::with_capacity(self.groups.len());
        let mut points = Vec::new();
        let mut normals = Vec::new();
        for (&id, elems) in &self.groups {
            points.clear();
            normals.clear();
            for &e in elems {
                let (x, q) = (positions_m[e as usize], orientations[e as usize]);
                let v = bonds.element_vertices_body(e as usize).map(|p| x + q * p);
                points.extend_from_slice(&v);
                for (slot, &f) in bonds.element_faces(e as usize).iter().enumerate() {
                    if f != NO_FACE && !bonds.is_face_broken(f as usize) {
                        continue;
                    }
                    let [p0, p1, p2] = [1, 2, 3].map(|k| v[(slot + k) % 4]);
                    let c = (p1 - p0).cross(p2 - p0);
                    normals.push((c, 0.5 * c.length()));
                }
            }
            let box_extents_m = box_extents(&points, &normals);
            out.push(FragmentSize {
                id,
                mass_kg: elems.iter().map(|&e| self.masses_kg[e as usize]).sum(),
                element_count: elems.len(),
                box_extents_m,
                sieve_size_m: box_extents_m[1],
            });
        }
        Ok(out)
    }
}

/// Cumulative passing mass fraction by sieve size: one point per distinct size,
/// ascending, the last at 1 (empty for no mass).
pub fn size_distribution(sizes: &[FragmentSize]) -> Vec<PsdPoint> {
    let total: f64 = sizes.iter().map(|s| s.mass_kg).sum();
    if total.is_nan() || total <= 0.0 {
        return Vec::new();
    }
    let mut sorted: Vec<(f64, f64)> = sizes.iter().map(|s| (s.sieve_size_m, s.mass_kg)).collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<PsdPoint> = Vec::new();
    let mut acc = 0.0;
    for (size, mass) in sorted {
        acc += mass;
        let fraction = acc / total;
        match out.last_mut() {
            Some(last) if last.size_m == size => last.passing_mass_fraction = fraction,
            _ => out.push(PsdPoint {
                size_m: size,
                passing_mass_fraction: fraction,
            }),
        }
    }
    out
}
