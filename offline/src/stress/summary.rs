//! What `vpg stress` reports of a recovery: the hot spots (most damaged surface nodes) and
//! the per-node fields of `stress.vtu`, from the dynamic recovery and, when run, the
//! quasi-static one.

use super::Recovery;
use crate::report::vtu::PointField;

impl Recovery {
    /// The `n` most damaged of `candidates` (node indices), most damaged first; ties by
    /// von Mises, then by node index, so the order is deterministic.
    pub fn hot_spots(&self, candidates: &[usize], n: usize) -> Vec<usize> {
        let node = |k: usize| &self.nodes[k];
        let mut order = candidates.to_vec();
        order.sort_by(|&x, &y| {
            node(y)
                .damage
                .total_cmp(&node(x).damage)
                .then(
                    node(y)
                        .max_von_mises_pa
                        .total_cmp(&node(x).max_von_mises_pa),
                )
                .then(x.cmp(&y))
        });
        order.truncate(n);
        order
    }

    /// The largest peak von Mises stress of any node (Pa; 0 without nodes).
    pub fn max_von_mises_pa(&self) -> f64 {
        self.nodes
            .iter()
            .map(|n| n.max_von_mises_pa)
            .fold(0.0, f64::max)
    }

    /// The largest damage of any node (one pass of the history; 0 without nodes).
    pub fn max_damage(&self) -> f64 {
        self.nodes.iter().map(|n| n.damage).fold(0.0, f64::max)
    }
}

/// The per-node fields of a recovery, one value (or normal) per mesh point, in the order
/// and with the names `stress.vtu` stores them.
#[derive(Clone, Debug)]
pub struct NodeFields {
    pub max_von_mises_pa: Vec<f64>,
    pub damage: Vec<f64>,
    /// Three components per node.
    pub critical_plane_normal: Vec<f64>,
    pub max_principal_pa: Vec<f64>,
    pub peak_signed_von_mises_pa: Vec<f64>,
    /// Repeats of the event to failure, capped at 1e30 (VTK readers choke on infinity).
    pub life_repeats: Vec<f64>,
    /// 1 on the nodes fatigue was evaluated at (the surface), 0 elsewhere.
    pub surface: Vec<f64>,
    pub damage_quasi_static: Option<Vec<f64>>,
    /// Components with shells: the surface each node's values are from (see
    /// [`super::Surface::code`]: 1 top, −1 bottom, 0 a solid or beam node).
    pub shell_surface: Option<Vec<f64>>,
}

impl NodeFields {
    /// The fields of `rec` (and `quasi_static`), `candidates` being the nodes fatigue was
    /// evaluated at.
    pub fn new(rec: &Recovery, quasi_static: Option<&Recovery>, candidates: &[usize]) -> Self {
        let each = |f: fn(&super::NodeResult) -> f64| rec.nodes.iter().map(f).collect();
        let damage: Vec<f64> = each(|n| n.damage);
        let mut surface = vec![0.0; rec.nodes.len()];
        candidates.iter().for_each(|&k| surface[k] = 1.0);
        Self {
            max_von_mises_pa: each(|n| n.max_von_mises_pa),
            critical_plane_normal: rec.nodes.iter().flat_map(|n| n.critical_normal).collect(),
            max_principal_pa: each(|n| n.max_principal_pa),
            peak_signed_von_mises_pa: each(|n| n.peak_signed_von_mises_pa),
            life_repeats: damage
                .iter()
                .map(|d| crate::fatigue::life_repeats(*d).min(1e30))
                .collect(),
            surface,
            damage_quasi_static: quasi_static.map(|r| r.nodes.iter().map(|n| n.damage).collect()),
            damage,
            shell_surface: None,
        }
    }

    /// Adds the `shell_surface` field when any node is a shell node.
    pub fn with_surfaces(mut self, surface: &[super::Surface]) -> Self {
        if surface.iter().any(|s| *s != super::Surface::Single) {
            self.shell_surface = Some(surface.iter().map(|s| s.code()).collect());
        }
        self
    }

    /// The fields as `stress.vtu` point data.
    pub fn point_fields(&self) -> Vec<PointField<'_>> {
        let one = |name, values| PointField {
            name,
            components: 1,
            values,
        };
        let mut fields = vec![
            one("max_von_mises_pa", &self.max_von_mises_pa),
            one("damage", &self.damage),
            PointField {
                name: "critical_plane_normal",
                components: 3,
                values: &self.critical_plane_normal,
            },
            one("max_principal_pa", &self.max_principal_pa),
            one("peak_signed_von_mises_pa", &self.peak_signed_von_mises_pa),
            one("life_repeats", &self.life_repeats),
            one("surface", &self.surface),
        ];
        if let Some(d) = &self.damage_quasi_static {
            fields.push(one("damage_quasi_static", d));
        }
        if let Some(s) = &self.shell_surface {
            fields.push(one("shell_surface", s));
        }
        fields
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stress::{MemoryReport, NodeResult};

    fn node(damage: f64, vm: f64) -> NodeResult {
        NodeResult {
            max_von_mises_pa: vm,
            peak_signed_von_mises_pa: -vm,
            max_principal_pa: vm,
            min_principal_pa: 0.0,
            damage,
            critical_normal: [0.0, 0.0, 1.0],
        }
    }

    #[test]
    fn hot_spots_rank_damage_then_stress_then_index() {
        let rec = Recovery {
            nodes: vec![
                node(0.5, 1.0),
                node(0.5, 2.0),
                node(0.9, 0.1),
                node(0.5, 2.0),
                node(9.0, 9.0),
            ],
            planes: 1,
            memory: MemoryReport {
                workers: 1,
                bytes_per_worker: 0,
                input_bytes: 0,
            },
        };
        // Node 4 is the most damaged but not a candidate (not on the surface).
        assert_eq!(rec.hot_spots(&[0, 1, 2, 3], 3), vec![2, 1, 3]);
        assert_eq!(rec.hot_spots(&[3, 1], 9), vec![1, 3]);
        assert_eq!((rec.max_damage(), rec.max_von_mises_pa()), (9.0, 9.0));
        let f = NodeFields::new(&rec, Some(&rec), &[1, 2]);
        assert_eq!(f.surface, vec![0.0, 1.0, 1.0, 0.0, 0.0]);
        assert_eq!(f.life_repeats[0], 2.0);
        let names: Vec<&str> = f.point_fields().iter().map(|p| p.name).collect();
        assert_eq!(
            names,
            [
                "max_von_mises_pa",
                "damage",
                "critical_plane_normal",
                "max_principal_pa",
                "peak_signed_von_mises_pa",
                "life_repeats",
                "surface",
                "damage_quasi_static"
            ]
        );
        assert_eq!(f.critical_plane_normal.len(), 15);
    }
}
