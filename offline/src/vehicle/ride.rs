//! # Ride modes on the tires, with their damping
//!
//! The car of a model file standing on its linearized tires: the modal stiffness `diag(ω²)`
//! plus each wheel's contact springs ([`on_tire_stiffness`]), and the damping the plant
//! applies to small motions about equilibrium ([`on_tire_damping_matrix`]): the structure's
//! modal damping, each damper table linearized at zero stroke rate
//! ([`damper_linear_rate_nspm`]) on its stroke row (so the damper's installation, its axis
//! and motion ratio, come from the mode shapes as in the plant), and the tire's vertical
//! damping on the contact point's vertical row. The damped on-tire modes
//! ([`on_tire_modes`]) are the eigenvalues of that linear system in first-order form,
//! projected on the undamped on-tire modes up to [`PROJECTION_HZ`]: each undamped ride mode
//! gets the damping ratio of the complex mode that is mostly it.

use nalgebra::{DMatrix, DVector};
use rt_core::model as rtm;

use super::modes;

/// Undamped on-tire modes up to this frequency span the space in which the damped modes
/// are solved: far above the wheel hops (10–16 Hz), so the coupling the dampers make to the
/// stiff modes above (strut rods on their top mounts, a few hundred Hz) is what it is in
/// the full model to well below 1 % of a ride mode's ζ.
pub const PROJECTION_HZ: f64 = 400.0;

/// The body and wheel-hop modes of a car lie below this (Hz).
pub const RIDE_HZ: f64 = 30.0;

/// Linearized rate (N·s/m) of a signed damper table (`velocity_mps` ascending, extension
/// positive) for small motions about zero stroke rate: the mean of the table's slopes just
/// below and just above 0. A stroke `X sin ωt` through a damper with slope `c_r` in
/// extension (rebound) and `c_b` in compression (bound) dissipates `π ω X² (c_r + c_b) / 2`
/// per cycle, as a linear damper of the mean rate does (equal energy per cycle).
pub fn damper_linear_rate_nspm(d: &rtm::Damper) -> f64 {
    let (bound, rebound) = damper_slopes_nspm(d);
    0.5 * (bound + rebound)
}

/// Slopes of a damper table just below (compression, bound) and just above (extension,
/// rebound) zero stroke rate (N·s/m).
pub fn damper_slopes_nspm(d: &rtm::Damper) -> (f64, f64) {
    (
        table_slope(&d.velocity_mps, &d.force_n, -1e-9),
        table_slope(&d.velocity_mps, &d.force_n, 1e-9),
    )
}

/// Slope of the piecewise-linear table at `x` (end segments extrapolated, as the plant does).
fn table_slope(v: &[f64], f: &[f64], x: f64) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let mut i = 0;
    while i + 2 < v.len() && x > v[i + 1] {
        i += 1;
    }
    (f[i + 1] - f[i]) / (v[i + 1] - v[i])
}

/// Stroke row of a two-point element (extension positive): `axis · (row_a − row_b)`.
fn stroke_row(model: &rtm::Model, a: usize, b: usize, axis: [f64; 3]) -> Option<DVector<f64>> {
    use rtm::Direction::{X, Y, Z};
    let n = model.n_modes();
    let (pa, pb) = (model.attachments.get(a)?, model.attachments.get(b)?);
    let mut g = DVector::zeros(n);
    for (k, dir) in [X, Y, Z].into_iter().enumerate() {
        let (ra, rb) = (pa.row(dir, n)?, pb.row(dir, n)?);
        for j in 0..n {
            g[j] += axis[k] * (ra[j] - rb[j]);
        }
    }
    Some(g)
}

fn add_outer(m: &mut DMatrix<f64>, c: f64, row: &[f64]) {
    let n = row.len();
    for i in 0..n {
        if row[i] == 0.0 {
            continue;
        }
        for j in 0..n {
            m[(i, j)] += c * row[i] * row[j];
        }
    }
}

/// The on-tire stiffness in the model's modal coordinates: `diag(ω²)` plus each wheel's
/// linear tire springs on its mode-shape rows, the springs the build stood the car on
/// ([`rtm::ContactSprings`]: vertical and lateral at the contact point, longitudinal at the
/// wheel centre; without them the vertical stiffness on the wheel centre's Z row).
pub fn on_tire_stiffness(model: &rtm::Model) -> Option<DMatrix<f64>> {
    ride_stiffness(model, Contact::Standing)
}

/// Which tire springs the ride analysis puts under the car.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Contact {
    /// Standing on the road (or on a rig's pans): the contact springs the build stood the car
    /// on, vertical and lateral at the contact point, longitudinal at the wheel centre. The
    /// lateral spring takes the contact point's track change: on the MacPherson front of the
    /// default car it raises the front-end bounce from 1.14 to 1.26 Hz.
    Standing,
    /// Rolling as the plant runs it: the tire's vertical spring and damper on the wheel
    /// centre's vertical row, where the plant applies `F_z`; no spring in the road plane (the
    /// plant has no lateral tire force, and a rolling tire's longitudinal and lateral forces
    /// come from slip, not from a contact-patch spring). Surge, sway and yaw stay at 0 Hz.
    Rolling,
}

/// The stiffness of the car on its tires ([`Contact`]) in the model's modal coordinates.
pub fn ride_stiffness(model: &rtm::Model, contact: Contact) -> Option<DMatrix<f64>> {
    let t = ride_terms(model, contact)?;
    Some(dense(&t.stiffness_diag, &t.springs))
}

/// The ride matrices as the model file holds them: a diagonal in the system modes plus
/// rank-one terms on mode-shape rows (coefficient, row), in the order they are summed.
struct RideTerms {
    /// `ω²` of each system mode.
    stiffness_diag: Vec<f64>,
    /// `2ζω` of each system mode.
    damping_diag: Vec<f64>,
    /// Tire springs (N/m) on their rows.
    springs: Vec<(f64, DVector<f64>)>,
    /// Linearized dampers and the tires' vertical damping (N·s/m) on their rows.
    dampers: Vec<(f64, DVector<f64>)>,
}

fn ride_terms(model: &rtm::Model, contact: Contact) -> Option<RideTerms> {
    use rtm::Direction::{X, Y, Z};
    let n = model.n_modes();
    let omega = |m: &rtm::Mode| 2.0 * std::f64::consts::PI * m.frequency_hz;
    let mut springs = Vec::new();
    for w in &model.wheels {
        let kz = w.tire.vertical_stiffness_npm;
        let centre = model.attachments.get(w.centre)?;
        let rows = match (&w.contact_springs, contact) {
            (Some(c), Contact::Standing) => {
                let contact = model.attachments.get(c.contact)?;
                vec![
                    (centre, X, c.longitudinal_stiffness_npm),
                    (contact, Y, c.lateral_stiffness_npm),
                    (contact, Z, kz),
                ]
            }
            _ => vec![(centre, Z, kz)],
        };
        for (a, dir, ks) in rows {
            springs.push((ks, DVector::from_column_slice(a.row(dir, n)?)));
        }
    }
    let mut dampers = Vec::new();
    for d in &model.dampers {
        dampers.push((
            damper_linear_rate_nspm(d),
            stroke_row(model, d.a, d.b, d.axis)?,
        ));
    }
    for w in &model.wheels {
        let at = match (&w.contact_springs, contact) {
            (Some(cs), Contact::Standing) => cs.contact,
            _ => w.centre,
        };
        let row = model.attachments.get(at)?.row(Z, n)?;
        dampers.push((
            w.tire.vertical_damping_nspm,
            DVector::from_column_slice(row),
        ));
    }
    Some(RideTerms {
        stiffness_diag: model.modes.iter().map(|m| omega(m) * omega(m)).collect(),
        damping_diag: model
            .modes
            .iter()
            .map(|m| 2.0 * m.damping_ratio * omega(m))
            .collect(),
        springs,
        dampers,
    })
}

/// `diag + Σ c·r·rᵀ`, dense.
fn dense(diag: &[f64], terms: &[(f64, DVector<f64>)]) -> DMatrix<f64> {
    let mut k = DMatrix::from_diagonal(&DVector::from_column_slice(diag));
    for (c, r) in terms {
        add_outer(&mut k, *c, r.as_slice());
    }
    k
}

/// Models with more system modes than this are solved in a reduced basis (below).
pub const RITZ_MIN_MODES: usize = 600;

/// In the reduced basis, the system modes up to this frequency are kept as they are; the
/// ones above enter only through their static response at the ride rows.
pub const RITZ_KEEP_HZ: f64 = 2.0 * PROJECTION_HZ;

/// The space the ride eigenproblems are solved in: `q = T·y`, with the ride matrices
/// projected on it. The full space (`T = I`) for small models; for large ones (the thesis
/// car: 3,564 modes, a dense solve of a minute and gigabytes) the system modes up to a
/// cut-off plus one residual-flexibility vector per ride row (mode acceleration: the
/// truncated modes' static response `Λ_t⁻¹·r_t` to a unit load on the row), orthonormalized.
/// The tire springs and dampers act only on those rows, so the static response of the car
/// on its tires is kept exactly and the modes far below the cut-off are resolved to the
/// truncated modes' dynamic share, `(ω/ω_cut)²` of their small static part.
struct RideBasis {
    /// Number of system modes.
    n: usize,
    /// `None`: the full space.
    kept: Option<Vec<usize>>,
    /// Orthonormal residual vectors (length n, zero on the kept modes).
    residual: Vec<DVector<f64>>,
    k: DMatrix<f64>,
    c: DMatrix<f64>,
}

impl RideBasis {
    fn full(t: &RideTerms) -> Self {
        RideBasis {
            n: t.stiffness_diag.len(),
            kept: None,
            residual: Vec::new(),
            k: dense(&t.stiffness_diag, &t.springs),
            c: dense(&t.damping_diag, &t.dampers),
        }
    }

    fn reduced(t: &RideTerms, keep_hz: f64) -> Self {
        let n = t.stiffness_diag.len();
        let w_keep = 2.0 * std::f64::consts::PI * keep_hz;
        let kept: Vec<usize> = (0..n)
            .filter(|&j| t.stiffness_diag[j] <= w_keep * w_keep)
            .collect();
        let is_kept = {
            let mut v = vec![false; n];
            kept.iter().for_each(|&j| v[j] = true);
            v
        };
        // Residual vectors, modified Gram-Schmidt in the identity (modal mass) metric.
        let mut residual: Vec<DVector<f64>> = Vec::new();
        for (_, r) in t.springs.iter().chain(&t.dampers) {
            let mut v = DVector::from_fn(n, |j, _| {
                if is_kept[j] {
                    0.0
                } else {
                    r[j] / t.stiffness_diag[j]
                }
            });
            let norm0 = v.norm();
            for u in &residual {
                let d = u.dot(&v);
                v.axpy(-d, u, 1.0);
            }
            let norm = v.norm();
            // A row whose truncated response the others already span adds nothing.
            if norm0 > 0.0 && norm > 1e-8 * norm0 {
                residual.push(v / norm);
            }
        }
        let r = kept.len() + residual.len();
        // Tᵀ·v of a full-space vector.
        let project = |v: &DVector<f64>| -> DVector<f64> {
            DVector::from_iterator(
                r,
                kept.iter()
                    .map(|&j| v[j])
                    .chain(residual.iter().map(|u| u.dot(v))),
            )
        };
        let project_matrix = |diag: &[f64], terms: &[(f64, DVector<f64>)]| {
            let mut m = DMatrix::zeros(r, r);
            for (a, &j) in kept.iter().enumerate() {
                m[(a, a)] = diag[j];
            }
            // The kept unit vectors and the residual vectors are orthogonal under the
            // diagonal too (disjoint supports).
            let off = kept.len();
            for (a, u) in residual.iter().enumerate() {
                for (b, w) in residual.iter().enumerate() {
                    m[(off + a, off + b)] = (0..n).map(|j| u[j] * diag[j] * w[j]).sum::<f64>();
                }
            }
            for (c, row) in terms {
                let p = project(row);
                add_outer(&mut m, *c, p.as_slice());
            }
            m
        };
        let k = project_matrix(&t.stiffness_diag, &t.springs);
        let c = project_matrix(&t.damping_diag, &t.dampers);
        RideBasis {
            n,
            kept: Some(kept),
            residual,
            k,
            c,
        }
    }

    /// `T·Y`: reduced vectors (columns) back in the model's modal coordinates.
    fn expand(&self, y: &DMatrix<f64>) -> DMatrix<f64> {
        let Some(kept) = &self.kept else {
            return y.clone();
        };
        let mut q = DMatrix::zeros(self.n, y.ncols());
        for c in 0..y.ncols() {
            for (a, &j) in kept.iter().enumerate() {
                q[(j, c)] = y[(a, c)];
            }
            for (b, u) in self.residual.iter().enumerate() {
                q.column_mut(c).axpy(y[(kept.len() + b, c)], u, 1.0);
            }
        }
        q
    }
}

/// The linear damping of the car on its tires in the model's modal coordinates:
/// `diag(2ζω)` of the structure, each damper's linearized rate on its stroke row, and the
/// tire's vertical damping on the vertical row where its vertical spring acts.
pub fn on_tire_damping_matrix(model: &rtm::Model) -> Option<DMatrix<f64>> {
    ride_damping_matrix(model, Contact::Standing)
}

/// The linear damping of the car on its tires ([`Contact`]): the tire's vertical damper on
/// the row where its vertical spring acts.
pub fn ride_damping_matrix(model: &rtm::Model, contact: Contact) -> Option<DMatrix<f64>> {
    let t = ride_terms(model, contact)?;
    Some(dense(&t.damping_diag, &t.dampers))
}

/// One ride mode of the car standing on its tires.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OnTireMode {
    /// Undamped natural frequency (Hz).
    pub frequency_hz: f64,
    /// Damping ratio of the damped (complex) mode that is mostly this one: `−Re λ / |λ|`;
    /// for an overdamped pair of real roots `λ₁, λ₂`, `−(λ₁ + λ₂) / (2√(λ₁λ₂))` (> 1).
    /// `None` for a mode at 0 Hz.
    pub damping_ratio: Option<f64>,
    /// Damped natural frequency `Im λ / 2π` (Hz); 0 when overdamped.
    pub damped_frequency_hz: f64,
    /// The classical (diagonal) estimate `φᵀCφ / 2ω`, for comparison.
    pub modal_damping_ratio: Option<f64>,
}

/// A damper as the ride analysis sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct DamperRate {
    pub name: String,
    /// Table slopes at zero stroke rate (N·s/m), compression and extension.
    pub bound_nspm: f64,
    pub rebound_nspm: f64,
    /// Their mean, the linearized rate ([`damper_linear_rate_nspm`]).
    pub linear_nspm: f64,
    /// The wheel whose travel it damps (the nearest to its lower end).
    pub wheel: String,
    /// Stroke per unit vertical travel of that wheel centre relative to the damper's upper
    /// end, in the on-tire mode with the most of that relative travel (the wheel's hop,
    /// where the body is nearly still): the installation ratio the plant applies.
    pub motion_ratio: f64,
    /// The linearized rate at the wheel, `linear_nspm · motion_ratio²` (N·s/m).
    pub wheel_rate_nspm: f64,
}

/// The ride analysis of a model file's car on its tires.
#[derive(Clone, Debug, PartialEq)]
pub struct OnTire {
    /// Every on-tire mode up to [`PROJECTION_HZ`], ascending.
    pub modes: Vec<OnTireMode>,
    pub dampers: Vec<DamperRate>,
}

/// The ride modes of a model file's car standing on its tires, ascending in undamped
/// frequency, with their damping ratios from the linearized dampers ([`on_tire_analysis`]).
pub fn on_tire_modes(model: &rtm::Model, max_modes: usize) -> Option<Vec<OnTireMode>> {
    on_tire_analysis(model, max_modes).map(|a| a.modes)
}

/// The ride modes with their damping ratios, and each damper's linearized rate and motion
/// ratio. `None` above `max_modes` modes (the dense eigenproblems are the build's job, not
/// an info query's) or when the model's rows are missing.
pub fn on_tire_analysis(model: &rtm::Model, max_modes: usize) -> Option<OnTire> {
    ride_analysis(model, max_modes, Contact::Standing)
}

/// The ride modes with their damping ratios on the tires of [`Contact`], and each damper's
/// linearized rate and motion ratio in them ([`on_tire_analysis`] is the standing car's).
pub fn ride_analysis(model: &rtm::Model, max_modes: usize, contact: Contact) -> Option<OnTire> {
    let keep_hz = (model.n_modes() > RITZ_MIN_MODES).then_some(RITZ_KEEP_HZ);
    ride_analysis_in(model, max_modes, contact, keep_hz)
}

/// [`ride_analysis`] with the basis chosen: `keep_hz = None` the full space, `Some(f)` the
/// system modes up to `f` plus the ride rows' residual vectors ([`RITZ_KEEP_HZ`]).
pub fn ride_analysis_in(
    model: &rtm::Model,
    max_modes: usize,
    contact: Contact,
    keep_hz: Option<f64>,
) -> Option<OnTire> {
    use rtm::Direction::Z;
    let n = model.n_modes();
    if n > max_modes {
        return None;
    }
    let terms = ride_terms(model, contact)?;
    let basis = match keep_hz {
        None => RideBasis::full(&terms),
        Some(f) => RideBasis::reduced(&terms, f),
    };
    drop(terms);
    let r = basis.k.nrows();
    let mut und =
        modes::solve_modes(&basis.k, &DMatrix::identity(r, r), super::RIGID_OMEGA2).ok()?;
    // The reduced eigenvectors, and the same modes in the model's coordinates.
    let y = std::mem::replace(&mut und.phi, DMatrix::zeros(0, 0));
    und.phi = basis.expand(&y);
    let c = &basis.c;
    let mut dampers = Vec::new();
    for d in &model.dampers {
        let g = stroke_row(model, d.a, d.b, d.axis)?;
        let lower = model.attachments.get(d.b)?.position_m;
        let w = model.wheels.iter().min_by(|x, y| {
            let dx = |w: &rtm::Wheel| (w.x_m - lower[0]).powi(2) + (w.y_m - lower[1]).powi(2);
            dx(x).total_cmp(&dx(y))
        })?;
        let rw = DVector::from_column_slice(model.attachments.get(w.centre)?.row(Z, n)?);
        let ru = DVector::from_column_slice(model.attachments.get(d.a)?.row(Z, n)?);
        let rel = rw - ru;
        let (mut best, mut mr) = (0.0, 0.0);
        // Among the ride modes only: a light part's mode far above (the strut rod on its top
        // mount) has a large mass-normalized amplitude at the damper's upper end.
        let w_ride = 2.0 * std::f64::consts::PI * RIDE_HZ;
        for i in 0..r {
            let phi = und.phi.column(i);
            let t = rel.dot(&phi);
            if und.omega2[i] > 0.0 && und.omega2[i] <= w_ride * w_ride && t.abs() > best {
                best = t.abs();
                mr = g.dot(&phi) / t;
            }
        }
        let (bound, rebound) = damper_slopes_nspm(d);
        let lin = 0.5 * (bound + rebound);
        dampers.push(DamperRate {
            name: d.name.clone(),
            bound_nspm: bound,
            rebound_nspm: rebound,
            linear_nspm: lin,
            wheel: w.name.clone(),
            // Compression when the wheel rises: report the ratio's magnitude.
            motion_ratio: mr.abs(),
            wheel_rate_nspm: lin * mr * mr,
        });
    }
    let w_max = 2.0 * std::f64::consts::PI * PROJECTION_HZ;
    let m = und
        .omega2
        .iter()
        .take_while(|&&w2| w2 <= w_max * w_max)
        .count()
        .max(1)
        .min(r);
    let phi = y.columns(0, m);
    let cr = phi.transpose() * c * phi;
    let omega: Vec<f64> = und.omega2[..m]
        .iter()
        .map(|w2| w2.max(0.0).sqrt())
        .collect();
    // First-order form of q̈ + C q̇ + Λ q = 0 in the undamped modal coordinates.
    let mut a = faer::Mat::<f64>::zeros(2 * m, 2 * m);
    for i in 0..m {
        a[(i, m + i)] = 1.0;
        a[(m + i, i)] = -omega[i] * omega[i];
        for j in 0..m {
            a[(m + i, m + j)] = -cr[(i, j)];
        }
    }
    let eig = a.eigen().ok()?;
    let (u, s) = (eig.U(), eig.S());
    // Each eigenvalue's share of each undamped mode: |x_i|² of its displacement part,
    // weighted by ω_i² so that a mode's displacement and velocity parts count alike.
    struct Root {
        re: f64,
        im: f64,
        share: Vec<f64>,
    }
    let mut roots = Vec::new();
    for e in 0..2 * m {
        let l = s.column_vector()[e];
        if l.im < 0.0 {
            continue;
        }
        let mut share: Vec<f64> = (0..m)
            .map(|i| {
                let x = u[(i, e)];
                let v = u[(m + i, e)];
                (x.re * x.re + x.im * x.im) * omega[i] * omega[i] + v.re * v.re + v.im * v.im
            })
            .collect();
        let tot: f64 = share.iter().sum();
        if tot > 0.0 {
            share.iter_mut().for_each(|x| *x /= tot);
        }
        roots.push(Root {
            re: l.re,
            im: l.im,
            share,
        });
    }
    // One complex root per mode, the strongest shares first; an overdamped mode takes the
    // two real roots that are most it.
    let mut taken = vec![false; roots.len()];
    let mut zeta: Vec<Option<(f64, f64)>> = vec![None; m];
    let scale = omega.iter().cloned().fold(1.0, f64::max);
    let is_complex = |r: &Root| r.im > 1e-9 * scale;
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (ri, r) in roots.iter().enumerate() {
        for (i, &sh) in r.share.iter().enumerate() {
            pairs.push((sh, ri, i));
        }
    }
    pairs.sort_by(|x, y| y.0.total_cmp(&x.0));
    for &(_, ri, i) in &pairs {
        let r = &roots[ri];
        if taken[ri] || zeta[i].is_some() || !is_complex(r) || omega[i] == 0.0 {
            continue;
        }
        taken[ri] = true;
        let mag = (r.re * r.re + r.im * r.im).sqrt();
        zeta[i] = Some((-r.re / mag, r.im / (2.0 * std::f64::consts::PI)));
    }
    let mut half: Vec<Option<usize>> = vec![None; m];
    for &(_, ri, i) in &pairs {
        let r = &roots[ri];
        if taken[ri] || zeta[i].is_some() || is_complex(r) || omega[i] == 0.0 {
            continue;
        }
        taken[ri] = true;
        match half[i] {
            None => half[i] = Some(ri),
            Some(r1) => {
                let (l1, l2) = (roots[r1].re, r.re);
                if l1 < 0.0 && l2 < 0.0 {
                    zeta[i] = Some((-(l1 + l2) / (2.0 * (l1 * l2).sqrt()), 0.0));
                }
            }
        }
    }
    let modes = (0..m)
        .map(|i| {
            let modal = (omega[i] > 0.0).then(|| cr[(i, i)] / (2.0 * omega[i]));
            let (z, fd) = match zeta[i] {
                Some((z, fd)) => (Some(z), fd),
                // Unpaired (a root shared by two nearly equal modes): the diagonal estimate.
                None => (
                    modal,
                    modal.map_or(0.0, |z| {
                        omega[i] * (1.0 - z * z).max(0.0).sqrt() / (2.0 * std::f64::consts::PI)
                    }),
                ),
            };
            OnTireMode {
                frequency_hz: und.frequency_hz(i),
                damping_ratio: z,
                damped_frequency_hz: fd,
                modal_damping_ratio: modal,
            }
        })
        .collect();
    Some(OnTire { modes, dampers })
}
