//! From a run log to what stress recovery reads: the flexible component picked by name, the
//! log checked to come from this very model file, and the component's modal coordinates
//! `η = map · q` for every logged cycle. `vpg stress` and the campaign jobs both start here,
//! so both refuse the same wrong logs with the same words.

use rt_core::log::ParsedLog;
use rt_core::model::{Component, Model};

use super::surfaces::{BottomShapes, SurfaceRecovery, recover_surfaces};
use super::{ModalHistory, RecoveryConfig, ShapeMatrix, StressError};

/// A component ready for [`super::recover`].
pub struct ComponentHistory<'m> {
    pub component: &'m Component,
    pub shapes: ShapeMatrix,
    pub history: ModalHistory,
    /// Node coordinates (m).
    pub points: Vec<[f64; 3]>,
    /// Surface nodes (fatigue candidates); empty when the model does not know its mesh.
    pub surface: Vec<usize>,
    /// The second surface of the shell nodes (`None` without shells).
    pub bottom: Option<BottomShapes>,
}

impl ComponentHistory<'_> {
    /// Nodes where fatigue is evaluated and hot spots are sought: the surface, or all.
    pub fn candidates(&self) -> Vec<usize> {
        if self.surface.is_empty() {
            (0..self.points.len()).collect()
        } else {
            self.surface.clone()
        }
    }

    /// Shell nodes (those with a second, bottom surface).
    pub fn shell_nodes(&self) -> usize {
        self.bottom.as_ref().map_or(0, |b| b.nodes.len())
    }

    /// Recovery and fatigue of nodes `range` (`0..n` for all) over `history` (the logged one
    /// or its quasi-static counterpart): fatigue at the surface nodes, on both surfaces of a
    /// shell node, each node keeping its worse surface. `cfg.fatigue_nodes` is ignored.
    pub fn recover(
        &self,
        history: &ModalHistory,
        range: std::ops::Range<usize>,
        cfg: &RecoveryConfig,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<SurfaceRecovery, StressError> {
        let fatigue = (!self.surface.is_empty()).then_some(self.surface.as_slice());
        recover_surfaces(
            &self.shapes,
            self.bottom.as_ref(),
            history,
            range,
            fatigue,
            cfg,
            progress,
        )
    }
}

/// Which input is wrong, and how. Callers prefix the file names.
#[derive(Debug, thiserror::Error)]
pub enum HistoryError {
    /// The model file (no such component, inconsistent component data).
    #[error("{0}")]
    Model(String),
    /// The log was written by another model (checksum, component identity).
    #[error("{0}")]
    NotOfModel(String),
    /// The log itself (no modal coordinates, gaps, order).
    #[error("{0}")]
    Log(String),
}

/// The component of `model` named `name` (exactly, else without regard to case unless that
/// is ambiguous).
pub fn find_component<'m>(model: &'m Model, name: &str) -> Result<&'m Component, HistoryError> {
    let folded: Vec<_> = model
        .components
        .iter()
        .filter(|c| c.name.eq_ignore_ascii_case(name))
        .collect();
    if folded.len() > 1 && !folded.iter().any(|c| c.name == name) {
        return Err(HistoryError::Model(format!(
            "component {name:?} is ambiguous without regard to case: {}",
            folded
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let names: Vec<&str> = model.components.iter().map(|c| c.name.as_str()).collect();
    model
        .components
        .iter()
        .find(|c| c.name == name)
        .or(folded.first().copied())
        .ok_or_else(|| {
            HistoryError::Model(format!(
                "no flexible component {name:?}; the model has {}",
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            ))
        })
}

/// The history of component `name` in `log`, checked against `model` (whose file has the
/// checksum `model_crc32`).
pub fn component_history<'m>(
    model: &'m Model,
    model_crc32: u32,
    log: &ParsedLog,
    name: &str,
) -> Result<ComponentHistory<'m>, HistoryError> {
    let comp = find_component(model, name)?;
    // The log must come from this very model file (its checksum), and know this component
    // with the same modes and data: modal coordinates of another model would give stresses
    // that look plausible and mean nothing.
    let h = &log.header;
    h.check_model(model, model_crc32, Some(&comp.name))
        .map_err(|e| HistoryError::NotOfModel(e.to_string()))?;
    // A residual layout was checked against the model above (its values per cycle).
    if h.modes == 0 || (h.residual.is_none() && h.modes as usize != model.n_modes()) {
        return Err(HistoryError::Log(format!(
            "the log holds {} system modal coordinates per cycle, the model has {} modes{}",
            h.modes,
            model.n_modes(),
            if h.modes == 0 {
                " (run was logged with --no-modes)"
            } else {
                ""
            }
        )));
    }
    let n_sys = model.n_modes();
    if comp.map.len() != comp.modes * n_sys {
        return Err(HistoryError::Model(format!(
            "component {}: map has {} values, expected {}",
            comp.name,
            comp.map.len(),
            comp.modes * n_sys
        )));
    }
    let shapes = ShapeMatrix::from_flat(&comp.stress_shapes, comp.modes)
        .map_err(|e| HistoryError::Model(format!("component {}: {e}", comp.name)))?;
    if comp.nodes_m.len() != 3 * shapes.n_nodes {
        return Err(HistoryError::Model(format!(
            "component {}: {} node coordinates for {} stress-shape nodes",
            comp.name,
            comp.nodes_m.len() / 3,
            shapes.n_nodes
        )));
    }
    let sb = &comp.shell_bottom;
    let bottom = if sb.nodes.is_empty() {
        None
    } else {
        let shapes = ShapeMatrix::from_flat(&sb.stress_shapes, comp.modes).map_err(|e| {
            HistoryError::Model(format!("component {} shell bottom: {e}", comp.name))
        })?;
        if shapes.n_nodes != sb.nodes.len() {
            return Err(HistoryError::Model(format!(
                "component {}: bottom-surface stress shapes for {} nodes, {} shell nodes",
                comp.name,
                shapes.n_nodes,
                sb.nodes.len()
            )));
        }
        Some(BottomShapes {
            nodes: sb.nodes.iter().map(|&k| k as usize).collect(),
            shapes,
        })
    };
    let points: Vec<[f64; 3]> = comp.nodes_m.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    // Fatigue cracks start at the surface: the critical-plane search and the hot spots run on
    // the surface nodes (all nodes when the model does not know its mesh).
    let surface: Vec<usize> = comp
        .mesh
        .surface_nodes
        .iter()
        .map(|&k| k as usize)
        .collect();

    // Component coordinates η = map · q for every logged cycle; cycles must be contiguous.
    // A residual-flexibility log: the modes not integrated come back as their quasi-static
    // coordinates from the logged row forces.
    let rows = log.system_modal_rows(model);
    if rows.len() < 2 {
        return Err(HistoryError::Log(format!(
            "{} complete cycles of modal coordinates; stress recovery needs a history",
            rows.len()
        )));
    }
    // Each cycle must follow the one before: a gap (dropped records) would fake stress
    // cycles, and a cycle out of order means the log is not one run's.
    let cycles = || rows.iter().map(|r| r.0);
    if let Some((p, c)) = cycles().zip(cycles().skip(1)).find(|&(p, c)| c <= p) {
        return Err(HistoryError::Log(format!(
            "cycle {c} follows cycle {p}: the modal records are out of order"
        )));
    }
    if let Some((p, c)) = cycles().zip(cycles().skip(1)).find(|&(p, c)| c != p + 1) {
        return Err(HistoryError::Log(format!(
            "{} cycles of modal coordinates are missing (dropped) after cycle {p}; a gap would fake stress cycles",
            c - p - 1
        )));
    }
    let mut eta = Vec::with_capacity(rows.len() * comp.modes);
    for (_, q) in rows.iter() {
        for i in 0..comp.modes {
            let row = &comp.map[i * n_sys..(i + 1) * n_sys];
            eta.push(row.iter().zip(q).map(|(m, &qv)| m * qv as f64).sum::<f64>());
        }
    }
    let history =
        ModalHistory::new(comp.modes, h.dt_s, eta).map_err(|e| HistoryError::Log(e.to_string()))?;
    Ok(ComponentHistory {
        component: comp,
        shapes,
        history,
        points,
        surface,
        bottom,
    })
}
