#!/usr/bin/env python3
"""Independent half-car cross-check of the vpg plant (issue 15, 'Done when').

A nonlinear pitch-plane half car (one side of the symmetric car: body heave and pitch, front
and rear wheel), built from the vehicle config (TOML: part masses, spring rates, hard points,
damper tables, bump and rebound stops, tire) and from `vpg model info --json` (total mass,
static wheel loads, wheel positions, each damper's motion ratio as the model's geometry gives
it). It imports nothing of vpg and shares none of its numerics: vpg steps a free-free modal
model exactly per mode with its element forces held over a 1 ms step; this integrates four
rigid bodies' equations of motion with a classical fixed-step Runge-Kutta 4 at 0.25 ms
(checked against 0.5 ms on every run: `integrator_error`). Its elements are the plant's laws
written again: the point tire F_z = k_z rho + c_z rho_dot (never negative, zero in the air),
the spring on the raw road under the wheel, the damper on the rate of the tandem-cam
enveloped road (Schmeitz 2004); the damper tables interpolated linearly (end segments
extrapolated) along the damper; the stops k1 p + k2 p^2 beyond their gaps.

Modes: the linearized half car (dampers at the mean of their bleed slopes, the tire's c_z)
gives undamped frequencies and damping ratios, compared with `vpg model info`'s `rolling`
modes (the car as the plant runs it: vertical tire springs only).

Run check (default): reads the plant's log exported as CSV (`vpg rig run --tire point --clock
stepped`, then `vpg log export --format csv`), drives the half car over the same road (CSV
track u_m,z_m) along the wheel paths the plant logged (`<wheel>.u_m`; at the design positions
moving at the speed if the log has none), and compares per axle, at the middle of each logged
step, the damper stroke, the wheel centre's and the body's heave and the tire force: Pearson
r, peaks.

Decay fit (--decay-after T): after time T (the last wheel off the obstacle) the body's heave
over the front and the rear axle is fitted, both channels at once, to an offset plus two
damped sinusoids with shared frequencies and damping ratios (variable projection: SciPy
least_squares on (f1, zeta1, f2, zeta2), the amplitudes by linear least squares inside).
Bounce (1.1 Hz) and pitch (1.3 Hz) are too close for one channel's logarithmic decrement:
they beat. The fit is made on the plant's log and, as a control of the method, on the half
car's own response, whose linear modes are known.

Prints one JSON object.

    check_halfcar.py --config vehicles/c_segment_sedan.toml --info info.json \\
        --road bump.csv --log run.csv --speed-kmh 50 [--decay-after 1.2]
"""

import argparse
import json
import math
import time
import tomllib

import numpy as np
from scipy.optimize import least_squares

G_DEFAULT = 9.81
RK4_STEP_S = 2.5e-4


def table(t):
    """Signed damper table (extension positive) from the config's magnitudes."""
    v = np.asarray(t["speed_mps"], float)
    fb = np.asarray(t["bound_force_n"], float)
    fr = np.asarray(t["rebound_force_n"], float)
    vs = np.concatenate([-v[:0:-1], v])
    fs = np.concatenate([-fb[:0:-1], fr])
    return [float(x) for x in vs], [float(x) for x in fs]


def interp_extrap(x, xs, fs):
    """Linear interpolation with the end segments extrapolated (plain floats: this runs
    400 000 times per road)."""
    n = len(xs)
    if x <= xs[1]:
        i = 0
    elif x >= xs[n - 2]:
        i = n - 2
    else:
        i = 1
        while x > xs[i + 1]:
            i += 1
    return fs[i] + (x - xs[i]) * (fs[i + 1] - fs[i]) / (xs[i + 1] - xs[i])


def bleed_rate(tab):
    """Mean of the table's slopes just below and above zero stroke rate (N s/m): the linear
    damper that dissipates as much per cycle of a small stroke."""
    xs, fs = tab
    k = xs.index(0.0)
    return 0.5 * ((fs[k] - fs[k - 1]) / (xs[k] - xs[k - 1]) + (fs[k + 1] - fs[k]) / (xs[k + 1] - xs[k]))


class Road:
    def __init__(self, path):
        u, z = [], []
        with open(path) as f:
            for line in f:
                line = line.strip()
                if not line or line.startswith("#") or line[0].isalpha():
                    continue
                a, b = line.split(",")[:2]
                u.append(float(a))
                z.append(float(b))
        self.u = np.asarray(u)
        self.z = np.asarray(z)

    def height(self, x):
        return np.interp(x, self.u, self.z)


class Envelope:
    """The tandem elliptical cam effective road (Schmeitz 2004, MF-Swift's ELLIPS_* defaults),
    written from its definition: each cam is the lower half of the super-ellipse
    (x/a)^c + (z/b)^c = 1 and rests at the lowest height at which it does not penetrate the
    road, w(x_c) = max_{|x - x_c| <= a} [z(x) - s(x - x_c)], s(d) = b - b (1 - |d/a|^c)^(1/c);
    two cams l_s apart give the effective height (w_f + w_r) / 2. Tabulated once on a grid of
    step dx along the road (vectorized over the grid) and interpolated."""

    def __init__(self, road, a, b, c, base, dx=0.005):
        k = int(math.floor(a / dx))
        d = np.arange(-k, k + 1) * dx
        inner = 1.0 - np.abs(d / a) ** c
        shape = np.where(inner <= 0.0, b, b - b * np.clip(inner, 0.0, None) ** (1.0 / c))
        self.x = np.arange(road.u[0] - 1.0, road.u[-1] + 1.0, dx)
        hf = self._cam(road, self.x + 0.5 * base, d, shape)
        hr = self._cam(road, self.x - 0.5 * base, d, shape)
        self.h = 0.5 * (hf + hr)
        self.dhdx = np.gradient(self.h, self.x)

    @staticmethod
    def _cam(road, xc, d, shape):
        w = np.full(len(xc), -np.inf)
        for dj, sj in zip(d, shape):
            w = np.maximum(w, road.height(xc + dj) - sj)
        return w

    def slope(self, x):
        return np.interp(x, self.x, self.dhdx)


def rigid_about_axis(mass, cg, inertia, point, axis_dir):
    """Moment of inertia of a rigid part about the axis through `point` along `axis_dir`
    (principal-axis inertia `inertia` about its cg along x, y, z; products ignored)."""
    d = np.asarray(axis_dir, float)
    d /= np.linalg.norm(d)
    r = np.asarray(cg, float) - np.asarray(point, float)
    r_perp = r - d * (r @ d)
    i_own = sum(inertia[k] * d[k] * d[k] for k in range(3))
    return i_own + mass * (r_perp @ r_perp)


def point_line_distance(p, a, b):
    p, a, b = (np.asarray(x, float) for x in (p, a, b))
    d = (b - a) / np.linalg.norm(b - a)
    r = p - a
    return float(np.linalg.norm(r - d * (r @ d)))


def half_car(cfg, info):
    """Half-car parameters (one side) from the config and the model info."""
    g = cfg.get("gravity_mps2", G_DEFAULT)
    f, r = cfg["front"], cfg["rear"]
    tire = cfg.get("tire", {})
    kz = tire.get("vertical_stiffness_npm", 230e3)
    cz = tire.get("vertical_damping_nspm", 150.0)
    # The tandem cam of the tire (MF-Swift defaults: a = b = free radius, order 1.8, base
    # 0.8 of the contact length 2 sqrt(2 r0 rho) at a 4 kN load), unless the config sets it.
    r0 = tire.get("free_radius_m", 0.3166)
    cam = {
        "half_length_m": r0, "half_height_m": r0, "order": 1.8,
        "base_m": 0.8 * 2.0 * math.sqrt(2.0 * r0 * 4000.0 / kz),
    }
    cam.update(tire.get("cam", {}))
    mr = {d["wheel"]: d["motion_ratio"] for d in info["damper_rates"]}
    loads = {w["name"]: w["static_load_n"] for w in info["wheels"]}
    xw = {w["name"]: w["x_m"] for w in info["wheels"]}

    # Front unsprung: knuckle (wheel, brake, strut tube) and the LCA's share, its inertia
    # about the inner pivot axis seen at the ball joint.
    lca = f["lca"]
    lever_f = point_line_distance(f["ball_joint_m"], f["lca_front_m"], f["lca_rear_m"])
    i_lca = rigid_about_axis(
        lca["mass_kg"], lca["cg_m"], lca["inertia_kgm2"], f["lca_front_m"],
        np.subtract(f["lca_rear_m"], f["lca_front_m"]),
    )
    mu_f = f["knuckle"]["mass_kg"] + i_lca / lever_f**2
    # Rear unsprung: the trailing arm's inertia about its pivot (y axis) seen at the wheel.
    arm = r["arm"]
    lever_r = math.hypot(r["wheel_centre_m"][0] - r["pivot_m"][0], r["wheel_centre_m"][2] - r["pivot_m"][2])
    i_arm = rigid_about_axis(arm["mass_kg"], arm["cg_m"], arm["inertia_kgm2"], r["pivot_m"], [0, 1, 0])
    mu_r = i_arm / lever_r**2

    # Sprung parts (x, z, mass, Iyy): body, subframe, strut rods, and the rest of the LCAs'
    # and arms' mass at their body-side pivots.
    parts = [
        (cfg["body"]["cg_m"], cfg["body"]["mass_kg"], cfg["body"]["inertia_kgm2"][1]),
        (cfg["subframe"]["cg_m"], cfg["subframe"]["mass_kg"], cfg["subframe"]["inertia_kgm2"][1]),
        (f["strut_rod"]["cg_m"], 2 * f["strut_rod"]["mass_kg"], 2 * f["strut_rod"]["inertia_kgm2"][1]),
        (np.mean([f["lca_front_m"], f["lca_rear_m"]], axis=0), 2 * (lca["mass_kg"] - i_lca / lever_f**2), 0.0),
        (r["pivot_m"], 2 * (arm["mass_kg"] - mu_r), 0.0),
    ]
    ms = sum(p[1] for p in parts)
    x_cg = sum(p[0][0] * p[1] for p in parts) / ms
    z_cg = sum(p[0][2] * p[1] for p in parts) / ms
    iyy = sum(p[2] + p[1] * ((p[0][0] - x_cg) ** 2 + (p[0][2] - z_cg) ** 2) for p in parts)

    # Wheel rates: the coil spring through its motion ratio squared (front: body to the seat
    # on the strut tube, along the strut, so the damper's ratio; rear: the spring's lever on
    # the arm), and the rubber bushings' torsion about the arms' pivot axes.
    mr_f, mr_r = mr["FL"], mr["RL"]
    k_spring_f = f["spring_rate_npm"]
    k_bush_f = (f["lca_front_bushing"]["k_rot_nmprad"][0] + f["lca_rear_bushing"]["k_rot_nmprad"][1]) / lever_f**2
    kw_f = k_spring_f * mr_f**2 + k_bush_f
    mr_spring_r = (r["pivot_m"][0] - r["spring_lower_m"][0]) / (r["pivot_m"][0] - r["wheel_centre_m"][0])
    k_bush_r = r["pivot_bushing"]["k_rot_nmprad"][0] / lever_r**2
    kw_r = r["spring_rate_npm"] * mr_spring_r**2 + k_bush_r

    dampers = [table(cfg["dampers"]["front"]), table(cfg["dampers"]["rear"])]
    return {
        "g": g,
        "ms": ms / 2.0,
        "iyy": iyy / 2.0,
        "a": xw["FL"] - x_cg,  # front axle ahead of the sprung cg
        "b": x_cg - xw["RL"],
        "x_front": xw["FL"],
        "x_rear": xw["RL"],
        "mu": [mu_f, mu_r],
        "kw": [kw_f, kw_r],
        "mr": [mr_f, mr_r],
        "kz": kz,
        "cz": cz,
        "cam": cam,
        "static_load": [loads["FL"], loads["RL"]],
        "damper": dampers,
        "damper_bleed_nspm": [bleed_rate(t) for t in dampers],
        "bump": [f["bump_stop"], r["bump_stop"]],
        "rebound": [f["rebound_stop"], r["rebound_stop"]],
        "total_mass_check": [ms + 2 * mu_f + 2 * mu_r, info["mass_kg"]],
    }


def linear_modes(p):
    """Modes of the linearized half car: undamped frequencies (Hz) and, from the first-order
    eigenproblem with the dampers at their bleed rate and the tire's c_z, the damping ratio
    of the complex mode nearest each (ascending)."""
    a, b = p["a"], p["b"]
    m = np.diag([p["ms"], p["iyy"], p["mu"][0], p["mu"][1]])
    k = np.zeros((4, 4))
    c = np.zeros((4, 4))
    for i, lever in enumerate([a, -b]):
        t = np.array([1.0, lever, 0.0, 0.0])
        t[2 + i] = -1.0
        k += p["kw"][i] * np.outer(t, t)
        c += p["damper_bleed_nspm"][i] * p["mr"][i] ** 2 * np.outer(t, t)
        e = np.zeros(4)
        e[2 + i] = 1.0
        k += p["kz"] * np.outer(e, e)
        c += p["cz"] * np.outer(e, e)
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(m, k)).real)
    hz = [math.sqrt(max(x, 0.0)) / (2 * math.pi) for x in w2]
    mi = np.linalg.inv(m)
    a1 = np.block([[np.zeros((4, 4)), np.eye(4)], [-mi @ k, -mi @ c]])
    lam, vec = np.linalg.eig(a1)
    # Each complex root goes to the undamped mode its displacement shape is most of (the
    # two wheel hops are 1.5 % apart: nearest |lambda| alone can give both the same root).
    w2u, phi = np.linalg.eig(np.linalg.solve(m, k))
    order = np.argsort(w2u.real)
    phi = phi[:, order].real
    zeta = [None] * 4
    damped_hz = [None] * 4
    roots = [i for i in range(8) if lam[i].imag > 0.0]
    pairs = []
    for r in roots:
        x = np.linalg.solve(phi, vec[:4, r])
        share = np.abs(x) ** 2 / np.sum(np.abs(x) ** 2)
        pairs += [(share[i], r, i) for i in range(4)]
    taken = set()
    for _, r, i in sorted(pairs, reverse=True):
        if r in taken or zeta[i] is not None:
            continue
        taken.add(r)
        zeta[i] = float(-lam[r].real / abs(lam[r]))
        damped_hz[i] = float(lam[r].imag / (2 * math.pi))
    return hz, zeta, damped_hz


def road_inputs(p, road, speed, s0, t, paths=None):
    """Raw road height and enveloped road rate under each wheel at times t (vectorized).
    `paths`: per wheel, (times, road coordinates) of the wheel centre to interpolate; by
    default the wheel's design position moving at `speed`."""
    cm = p["cam"]
    env = Envelope(road, cm["half_length_m"], cm["half_height_m"], cm["order"], cm["base_m"])
    out = []
    for i, x in enumerate((p["x_front"], p["x_rear"])):
        if paths is None:
            u, ud = s0 + speed * t + x, np.full(len(t), speed)
        else:
            u = np.interp(t, *paths[i])
            ud = np.gradient(u, t)
        out.append((road.height(u), env.slope(u) * ud))
    return out


def logged_paths(log, p, s0, speed):
    """The wheel centres' road coordinates as the plant logged them (`<wheel>.u_m`: design
    position plus the hub's longitudinal deviation, which reaches +11 mm at the curb, 0.8 ms
    at 50 km/h). The half car has no longitudinal freedom; the plant's wheel path is its
    input, like the road. Logged at the middle of each 1 ms step (where the plant evaluates
    its elements), so at t - dt/2; from the design position at t = 0."""
    t = log["t_s"]
    dt = float(t[1] - t[0])
    out = []
    for w, x in (("FL", p["x_front"]), ("RL", p["x_rear"])):
        u = log[f"{w}.u_m"]
        tk = np.concatenate([[0.0], t - 0.5 * dt, [t[-1] + dt]])
        uk = np.concatenate([[s0 + x], u, [u[-1] + 1.5 * dt * speed]])
        out.append((tk, uk))
    return out


class HalfCar:
    def __init__(self, p):
        self.p = p
        # Plain floats in tuples, per axle: this runs 4 times per step, 16 000 steps per
        # 4 s road (dict look-ups and numpy scalars would triple its cost).
        self.axle = []
        for i, lever in enumerate([p["a"], -p["b"]]):
            bs, rs = p["bump"][i], p["rebound"][i]
            self.axle.append((
                float(p["static_load"][i] / p["kz"]), float(lever), float(p["mr"][i]), float(p["kw"][i]),
                p["damper"][i][0], p["damper"][i][1],
                float(bs["clearance_m"]), float(bs["stiffness_npm"]), float(bs.get("stiffness2_npm2", 0.0)),
                float(rs["clearance_m"]), float(rs["stiffness_npm"]), float(rs.get("stiffness2_npm2", 0.0)),
            ))
        self.kz, self.cz = float(p["kz"]), float(p["cz"])
        self.levers = [p["a"], -p["b"]]

    def forces(self, y, h, hd):
        """Tire forces, strokes, and the suspension's force on the body (up positive,
        deviation from static) per axle, from state y and the road under each wheel."""
        zb, th = y[0], y[1]
        vb, om = y[4], y[5]
        kz, cz = self.kz, self.cz
        fz, stroke, fsusp = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
        for i in range(2):
            defl0, lever, mr, kw, dv, df, bgap, bk1, bk2, rgap, rk1, rk2 = self.axle[i]
            zw, vw = y[2 + i], y[6 + i]
            rho = defl0 + h[i] - zw
            f = kz * rho + cz * (hd[i] - vw) if rho > 0.0 else 0.0
            fz[i] = f if f > 0.0 else 0.0
            # Wheel travel against the body (extension positive) and the damper along it.
            rel = zb + lever * th - zw
            s, sd = mr * rel, mr * (vb + lever * om - vw)
            fd = interp_extrap(sd, dv, df)
            pb = -s - bgap
            f_bump = bk1 * pb + bk2 * pb * pb if pb > 0.0 else 0.0
            pr = s - rgap
            f_reb = rk1 * pr + rk2 * pr * pr if pr > 0.0 else 0.0
            stroke[i] = s
            fsusp[i] = -kw * rel + mr * (-fd + f_bump - f_reb)
        return fz, stroke, fsusp

    def rhs(self, y, h, hd):
        p = self.p
        fz, _, fs = self.forces(y, h, hd)
        return [
            y[4], y[5], y[6], y[7],
            (fs[0] + fs[1]) / p["ms"],
            (p["a"] * fs[0] - p["b"] * fs[1]) / p["iyy"],
            (fz[0] - p["static_load"][0] - fs[0]) / p["mu"][0],
            (fz[1] - p["static_load"][1] - fs[1]) / p["mu"][1],
        ]

    def simulate(self, road, speed, s0, t_end, step_s, paths=None):
        """Classical RK4 at a fixed step from rest at static equilibrium (the road is flat
        under both wheels at the start); returns the state and outputs at every step."""
        n = int(round(t_end / step_s))
        # Road under the wheels at every half step (RK4 evaluates t, t + h/2, t + h).
        th = np.arange(2 * n + 1) * (0.5 * step_s)
        (hf, hdf), (hr, hdr) = road_inputs(self.p, road, speed, s0, th, paths)
        hf, hdf, hr, hdr = (x.tolist() for x in (hf, hdf, hr, hdr))
        y = [0.0, 0.0, hf[0], hr[0], 0.0, 0.0, 0.0, 0.0]
        ys = [y]
        hs, h2, h6 = step_s, 0.5 * step_s, step_s / 6.0
        rhs = self.rhs
        for k in range(n):
            j = 2 * k
            r0 = ((hf[j], hr[j]), (hdf[j], hdr[j]))
            r1 = ((hf[j + 1], hr[j + 1]), (hdf[j + 1], hdr[j + 1]))
            r2 = ((hf[j + 2], hr[j + 2]), (hdf[j + 2], hdr[j + 2]))
            k1 = rhs(y, *r0)
            k2 = rhs([a + h2 * b for a, b in zip(y, k1)], *r1)
            k3 = rhs([a + h2 * b for a, b in zip(y, k2)], *r1)
            k4 = rhs([a + hs * b for a, b in zip(y, k3)], *r2)
            y = [a + h6 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(y, k1, k2, k3, k4)]
            ys.append(y)
        ys = np.asarray(ys)
        tt = np.arange(n + 1) * step_s
        fz = np.zeros((n + 1, 2))
        stroke = np.zeros((n + 1, 2))
        for k in range(n + 1):
            j = 2 * k
            f, s, _ = self.forces(ys[k].tolist(), (hf[j], hr[j]), (hdf[j], hdr[j]))
            fz[k], stroke[k] = f, s
        zb_axle = np.stack([ys[:, 0] + lv * ys[:, 1] for lv in self.levers], axis=1)
        return {"t": tt, "y": ys, "fz": fz, "stroke": stroke, "zw": ys[:, 2:4], "zb_axle": zb_axle}


def resample(res, t):
    """The simulation's outputs at the log's times (linear interpolation on the RK4 grid)."""
    return {k: np.stack([np.interp(t, res["t"], v[:, i]) for i in range(2)], axis=1)
            for k, v in res.items() if k in ("fz", "stroke", "zw", "zb_axle")}


def read_log(path):
    with open(path) as f:
        lines = [ln for ln in f if ln.strip() and not ln.startswith("#")]
    head = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return {h: data[:, i] for i, h in enumerate(head)}


def pearson(x, y):
    x, y = x - x.mean(), y - y.mean()
    return float((x @ y) / math.sqrt((x @ x) * (y @ y)))


def two_mode_fit(t, ys, guess):
    """Fits channels ys (k x n) to o_c + sum_m exp(-z_m w_m t)(A_cm cos w_dm t + B_cm sin w_dm t),
    two modes (f_m = |lambda_m| / 2 pi, z_m) shared by all channels. Returns modes sorted by frequency
    and the fit's relative RMS residual."""
    t = t - t[0]

    def basis(x):
        cols = [np.ones_like(t)]
        for m in range(2):
            f, z = x[2 * m], x[2 * m + 1]
            w = 2 * math.pi * f
            wd = w * math.sqrt(max(1.0 - z * z, 1e-12))
            e = np.exp(-z * w * t)
            cols += [e * np.cos(wd * t), e * np.sin(wd * t)]
        return np.stack(cols, axis=1)

    def resid(x):
        b = basis(x)
        out = []
        for y in ys:
            coef, *_ = np.linalg.lstsq(b, y, rcond=None)
            out.append(b @ coef - y)
        return np.concatenate(out)

    fit = least_squares(resid, guess, bounds=([0.3, 0.01, 0.3, 0.01], [5.0, 0.95, 5.0, 0.95]),
                        x_scale=[0.1, 0.05, 0.1, 0.05])
    x = fit.x
    modes = sorted([(x[0], x[1]), (x[2], x[3])])
    rel = math.sqrt(np.mean(fit.fun**2)) / math.sqrt(np.mean(np.concatenate([y - y.mean() for y in ys]) ** 2))
    return {
        # |lambda| / 2 pi, the damped frequency Im(lambda) / 2 pi, and -Re(lambda) / |lambda|.
        "hz": [m[0] for m in modes],
        "damped_hz": [m[0] * math.sqrt(1.0 - m[1] ** 2) for m in modes],
        "zeta": [m[1] for m in modes],
        "relative_rms_residual": rel,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--info", required=True, help="vpg model info --json output")
    ap.add_argument("--road", required=True, help="road track CSV (u_m,z_m)")
    ap.add_argument("--log", required=True, help="vpg log export --format csv output")
    ap.add_argument("--speed-kmh", type=float, required=True)
    ap.add_argument("--decay-after", type=float, help="fit the free decay after this time (s)")
    args = ap.parse_args()
    t_start = time.monotonic()
    with open(args.config, "rb") as f:
        cfg = tomllib.load(f)
    with open(args.info) as f:
        info = json.load(f)
    p = half_car(cfg, info)
    road = Road(args.road)
    log = read_log(args.log)
    t = log["t_s"]
    speed = args.speed_kmh / 3.6
    # The log's row at t holds the state after the step that ends at t; s_m is the reference's
    # road coordinate then.
    s0 = float(log["s_m"][0] - speed * t[0])
    paths = logged_paths(log, p, s0, speed) if "FL.u_m" in log else None
    hcar = HalfCar(p)
    res = hcar.simulate(road, speed, s0, float(t[-1]), RK4_STEP_S, paths)
    coarse = hcar.simulate(road, speed, s0, float(t[-1]), 2 * RK4_STEP_S, paths)
    # Every logged element output (tire force and deflection, damper stroke) is the plant's
    # value at the middle of the step that ends at the row's t: compare the half car there.
    # (At the curb's 20 kN step in F_z, half a step apart is r 0.978 instead of 0.997.)
    t_mid = t - 0.5 * float(t[1] - t[0])
    hc = resample(res, t_mid)
    hc2 = resample(coarse, t_mid)
    t_sim = time.monotonic() - t_start

    hz, zeta, damped_hz = linear_modes(p)
    rolling = info.get("rolling") or []
    report = {
        "half_car": {
            "sprung_mass_kg": p["ms"], "pitch_inertia_kgm2": p["iyy"], "a_m": p["a"], "b_m": p["b"],
            "unsprung_mass_kg": p["mu"], "wheel_rate_npm": p["kw"], "motion_ratio": p["mr"],
            "damper_bleed_nspm": p["damper_bleed_nspm"],
            "mass_check_kg": p["total_mass_check"],
            "linear_hz": hz,
            "linear_zeta": zeta,
            "linear_damped_hz": damped_hz,
            "vpg_rolling_hz": [m["frequency_hz"] for m in rolling if 0.1 < m["frequency_hz"] <= 20.0],
            "vpg_rolling_zeta": [m["damping_ratio"] for m in rolling if 0.1 < m["frequency_hz"] <= 20.0],
            "vpg_rolling_damped_hz": [m["damped_frequency_hz"] for m in rolling if 0.1 < m["frequency_hz"] <= 20.0],
            "vpg_standing_hz": [x for x in (info.get("on_tires_hz") or []) if 0.1 < x <= 20.0],
        },
        "integrator": f"RK4, fixed step {RK4_STEP_S * 1e3} ms",
        # Largest difference between the step's and the double step's solutions, relative to
        # the signal's range: the step's is about 16 times closer (fourth order).
        "integrator_error": max(
            float(np.abs(hc[k] - hc2[k]).max() / np.ptp(hc[k])) for k in ("fz", "stroke", "zb_axle")
        ),
        "simulate_s": t_sim,
        "axles": {},
    }
    worst_r, worst_peak = 1.0, 0.0
    zb_log = []
    for i, (axle, wheel) in enumerate([("front", "FL"), ("rear", "RL")]):
        stroke = log[f"damper_{wheel}.stroke_m"]
        fz = log[f"{wheel}.contact_fz_n"] if f"{wheel}.contact_fz_n" in log else log[f"{wheel}.fz_n"]
        defl = log[f"{wheel}.deflection_m"]
        road_m = log[f"{wheel}.road_m"]
        zw = road_m + p["static_load"][i] / p["kz"] - defl
        zb = zw + stroke / p["mr"][i]
        zb_log.append(zb)
        a = {
            "r_stroke": pearson(stroke, hc["stroke"][:, i]),
            "r_wheel_z": pearson(zw, hc["zw"][:, i]),
            "r_body_z": pearson(zb, hc["zb_axle"][:, i]),
            "r_fz": pearson(fz, hc["fz"][:, i]),
            "peak_fz_n": [float(fz.max()), float(hc["fz"][:, i].max())],
            "peak_compression_m": [float(-stroke.min()), float(-hc["stroke"][:, i].min())],
            "peak_body_z_m": [float(np.abs(zb).max()), float(np.abs(hc["zb_axle"][:, i]).max())],
        }
        a["peak_fz_error"] = a["peak_fz_n"][0] / a["peak_fz_n"][1] - 1.0
        report["axles"][axle] = a
        worst_r = min(worst_r, a["r_stroke"], a["r_wheel_z"], a["r_body_z"])
        worst_peak = max(worst_peak, abs(a["peak_fz_error"]))
    report["worst_r"] = worst_r
    report["worst_peak_fz_error"] = worst_peak

    if args.decay_after is not None:
        sel = t >= args.decay_after
        guess = [hz[0], zeta[0], hz[1], zeta[1]]
        plant = two_mode_fit(t[sel], [z[sel] for z in zb_log], guess)
        own = two_mode_fit(t[sel], [hc["zb_axle"][sel, i] for i in range(2)], guess)
        # Largest stroke rate in the window: below the tables' knee (0.131 m/s) the dampers
        # run on their bleed slopes, the rates the linear ζ are computed from.
        rate = max(float(np.abs(np.gradient(log[f"damper_{w}.stroke_m"][sel], t[sel])).max()) for w in ("FL", "RL"))
        report["decay"] = {
            "after_s": args.decay_after,
            "plant_fit": plant,
            "half_car_fit": own,
            "max_stroke_rate_mps": rate,
        }
    report["total_s"] = time.monotonic() - t_start
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
