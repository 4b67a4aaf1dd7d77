//! Connected groups of particles (union–find with path halving): the chains of
//! `contact::cluster_labels`, and the clusters and contact groups of the ring-Schur solver.

/// Particles joined pairwise; each group's root is its smallest index.
pub struct Groups {
    parent: Vec<usize>,
}

impl Groups {
    /// `n` particles, each alone.
    pub fn new(n: usize) -> Self {
        Groups {
            parent: (0..n).collect(),
        }
    }

    /// The smallest index of `i`'s group.
    pub fn root(&mut self, mut i: usize) -> usize {
        let p = &mut self.parent;
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }

    /// Put `i` and `j` in one group.
    pub fn join(&mut self, i: usize, j: usize) {
        let (a, b) = (self.root(i), self.root(j));
        self.parent[a.max(b)] = a.min(b);
    }

    /// Join the particle pairs of `pairs`; a pair with the wall (`None`) joins nothing.
    pub fn join_pairs(&mut self, pairs: impl IntoIterator<Item = (usize, Option<usize>)>) {
        for (i, j) in pairs {
            if let Some(j) = j {
                self.join(i, j);
            }
        }
    }

    /// Each particle's root.
    pub fn labels(&mut self) -> Vec<usize> {
        (0..self.parent.len()).map(|i| self.root(i)).collect()
    }

    /// The groups, each in increasing index, ordered by their smallest index.
    pub fn members(&mut self) -> Vec<Vec<usize>> {
        let mut of_root: Vec<Vec<usize>> = vec![Vec::new(); self.parent.len()];
        for (i, r) in self.labels().into_iter().enumerate() {
            of_root[r].push(i);
        }
        of_root.retain(|m| !m.is_empty());
        of_root
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joined_pairs_form_groups_rooted_at_their_smallest_index() {
        let mut g = Groups::new(6);
        g.join(4, 1);
        g.join_pairs([(5, Some(4)), (2, None), (3, Some(0))]);
        assert_eq!(g.labels(), vec![0, 1, 2, 0, 1, 1]);
        assert_eq!(g.members(), vec![vec![0, 3], vec![1, 4, 5], vec![2]]);
    }
}
