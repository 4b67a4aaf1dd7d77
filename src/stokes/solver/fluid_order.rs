//! The fluid's pivot order for the coupled LDLᵀ (`monolithic::ordering`), kept for a whole run.
use std::cell::OnceCell;
use std::rc::Rc;

/// The fluid's place in the pivot order, shared by the coupled systems of one run: a run
/// whose particle list changes (a channel) sets its coupled system up again, and the fluid
/// unknowns, hence their nested dissection, stay the same. Rank 0 holds the places; the
/// other ranks an empty list once it is known.
#[derive(Debug, Clone, Default)]
pub struct FluidOrder(Rc<OnceCell<Vec<usize>>>);

impl FluidOrder {
    /// The places, once the first analysis of the run computed them.
    pub fn get(&self) -> Option<&Vec<usize>> {
        self.0.get()
    }

    /// Keep the places computed by the first analysis (collective: every rank keeps its part).
    pub fn set(&self, position: Vec<usize>) {
        if self.0.set(position).is_err() {
            unreachable!("the fluid is ordered once per run");
        }
    }
}
