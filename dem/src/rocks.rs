//! Per-body rock, fragment and damage queries: what a frame shows of the breakage.
//!
//! Computed on demand from the checkpointed state (the rock records, the bond set), never
//! in the step: a frame pays for them, the time step does not.
//!
//! **Invariant:** the ids are body indices, so they are unique in a world and the same for
//! the same history whatever the thread count: a rock is known by the rigid body it
//! replaced (or its first element), a fragment by its smallest element.

use krossa_fracture::FragmentTracker;

use crate::{DemError, World};

impl World {
    /// Per body, the rock it belongs to: for an element of a bonded rock the rock's
    /// [`crate::RockRecord::rock_id`] (the rigid body that [`World::break_rock`] replaced,
    /// or the first element of a rock added by [`World::add_bonded_rock`]); for any other
    /// body (a rigid rock, a loose element) its own index.
    pub fn rock_ids(&self) -> Vec<u32> {
        let n = self.bodies().len();
        let mut ids: Vec<u32> = (0..n as u32).collect();
        for r in &self.state().rocks {
            let (start, end) = (r.first_body as usize, (r.first_body + r.bodies) as usize);
            for id in &mut ids[start.min(n)..end.min(n)] {
                *id = r.rock_id;
            }
        }
        ids
    }

    /// Per body, its fragment: the smallest body index among the elements connected to it
    /// by unbroken face bonds ([`FragmentTracker`]); a body with no bonds is a fragment of
    /// its own (its own index). Builds the components afresh: O(bodies + bonds).
    ///
    /// # Errors
    /// [`DemError::Fracture`] if the bond set spans more elements than the world has
    /// bodies (a state no public call produces).
    pub fn fragment_ids(&self) -> Result<Vec<u32>, DemError> {
        let mut ids: Vec<u32> = (0..self.bodies().len() as u32).collect();
        if let Some(bonds) = self.bonds() {
            let mut tracker = FragmentTracker::new(bonds, &self.bodies().mass_kg)?;
            for (e, id) in ids.iter_mut().enumerate().take(bonds.element_count()) {
                if let Some(f) = tracker.fragment_of(bonds, e as u32) {
                    *id = f;
                }
            }
        }
        Ok(ids)
    }

    /// Per body, the largest damage over the node springs of its bonded faces
    /// ([`krossa_fracture::BondSet::element_max_damage`]; 1 where a spring broke at onset);
    /// 0 for a body with no bonds.
    pub fn element_damage(&self) -> Vec<f64> {
        let n = self.bodies().len();
        match self.bonds() {
            Some(bonds) => (0..n).map(|e| bonds.element_max_damage(e)).collect(),
            None => vec![0.0; n],
        }
    }
}
