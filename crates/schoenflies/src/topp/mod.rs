//! Time-optimal path parameterisation by reachability analysis (TOPP-RA; Pham & Pham,
//! "A new approach to time-optimal path parameterization based on reachability analysis",
//! IEEE T-RO 2018), with the exact dynamics of the closed-chain robot and joint friction.
//!
//! A path `s -> pose(s)`, `s` in `[0, s_end]` [m] (the Python side uses a weighted arc length),
//! is followed with some timing `s(t)`. Along it, by inverse geometry,
//! `theta(s)`, `theta' = d theta/ds`, `theta''`, so `theta_dot = theta' s_dot` and
//! `theta_ddot = theta' s_ddot + theta'' s_dot^2`; the inverse dynamics (Eq. 23) becomes
//!
//! `tau = a(s) s_ddot + b(s) s_dot^2 + c(s) + d(s) s_dot + f(s) phi(s_dot)`,
//!
//! with `a = M theta'`, `b = M theta'' + C(theta, theta') theta'` (the velocity terms are
//! quadratic in `theta_dot`), `c = G`, the viscous term `d_i = viscous_i theta'_i` (linear in
//! `s_dot`) and the Coulomb term `f_i = coulomb_i sign(theta'_i)` with
//! `phi = tanh(|theta'_i| s_dot / velocity_scale)` in `[0, 1)` for `s_dot >= 0`.
//!
//! The viscous term is what the `toppra` library cannot take (its issue #92: its constraints
//! must be linear in `(s_ddot, s_dot^2)`, and `d s_dot = d sqrt(x)` is not). Here the state is
//! kept as `y = s_dot`: with `x = y^2` and the control `u = s_ddot` constant on each grid
//! interval (`x_{i+1} = x_i + 2 (s_{i+1} - s_i) u_i`), every constraint of TOPP-RA's
//! one-step sets is a *quadratic inequality in y*, so the controllable and reachable sets are
//! found exactly from the roots of those quadratics (no LP, no linearisation). The smooth
//! Coulomb term is bounded by its two extremes (`phi = 0` and `phi = 1`): a torque limit that
//! holds at both holds for every `phi` in between, so the constraint is safe at low speeds and
//! exact once `|theta_dot_i|` is a few `velocity_scale`.
//!
//! TOPP-RA (collocation) enforces the limits at the grid points only. After the passes,
//! [`time_optimal`] evaluates the torques at the middle and the far end of every interval
//! (with that interval's `u`) and, if a limit is exceeded there, tightens that joint's limit
//! by the excess and solves again, so the result stays within the limits along the whole
//! path (up to the `O(ds^2)` curvature of the torque between check points).

use nalgebra::Vector4;

pub mod path;
mod piece;

pub use path::PathTable;
pub use piece::{
    time_optimal_piece, time_optimal_pieces, PathPlace, PieceError, PieceModel, PieceTiming,
    Refinement, MAX_GRID_POINTS, MAX_REFINE_FACTOR, MAX_REFINE_LEVELS,
};

use crate::config::Configuration;
use crate::dynamics::{Friction, MassModel};
use crate::error::{check_finite, At, Error, Result};
use crate::kinematics::{Mode, Model};
use crate::params::N_LIMBS;

/// Path dynamics at one point `s` of a path (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    /// `theta(s)` [rad].
    pub theta: Vector4<f64>,
    /// `theta'(s) = d theta / ds` [rad/m].
    pub theta_s: Vector4<f64>,
    /// `theta''(s)` [rad/m^2].
    pub theta_ss: Vector4<f64>,
    /// `a = M theta'`: torque per unit `s_ddot` [N m s^2/m].
    pub a: Vector4<f64>,
    /// `b = M theta'' + C(theta, theta') theta'`: torque per unit `s_dot^2` [N m s^2/m^2].
    pub b: Vector4<f64>,
    /// `c = G(theta)`: gravity torque [N m].
    pub c: Vector4<f64>,
    /// `d_i = viscous_i theta'_i`: viscous torque per unit `s_dot` [N m s/m].
    pub d: Vector4<f64>,
    /// `f_i = coulomb_i sign(theta'_i)`: Coulomb torque at speed, for `s_dot > 0` [N m].
    pub f: Vector4<f64>,
    /// `det J_x` [m^4 * (m/rad)] and the diagonal `J_theta,ii` [m^2/rad]: a sign change
    /// between neighbouring path points is a parallel or serial singularity between them.
    pub det_jx: f64,
    pub jtheta: Vector4<f64>,
}

impl PathPoint {
    /// Joint torques [N m] at path acceleration `s_ddot` [m/s^2] and speed `s_dot` [m/s]
    /// (`s_dot >= 0`), with the Coulomb term at `coulomb_fraction` of its value (in `[0, 1]`).
    #[inline]
    pub fn torque(&self, s_ddot: f64, s_dot: f64, coulomb_fraction: f64) -> Vector4<f64> {
        self.a * s_ddot
            + self.b * (s_dot * s_dot)
            + self.c
            + self.d * s_dot
            + self.f * coulomb_fraction
    }
}

impl PathPoint {
    /// The quadratic interpolant through `self` (at 0), `mid` (at 1/2) and `end` (at 1),
    /// evaluated at `w` in `[0, 1]`.
    pub fn quadratic(&self, mid: &PathPoint, end: &PathPoint, w: f64) -> PathPoint {
        let (l0, lm, l1) = (
            2.0 * (w - 0.5) * (w - 1.0),
            -4.0 * w * (w - 1.0),
            2.0 * w * (w - 0.5),
        );
        let f = |a: &Vector4<f64>, b: &Vector4<f64>, c: &Vector4<f64>| a * l0 + b * lm + c * l1;
        PathPoint {
            theta: f(&self.theta, &mid.theta, &end.theta),
            theta_s: f(&self.theta_s, &mid.theta_s, &end.theta_s),
            theta_ss: f(&self.theta_ss, &mid.theta_ss, &end.theta_ss),
            a: f(&self.a, &mid.a, &end.a),
            b: f(&self.b, &mid.b, &end.b),
            c: f(&self.c, &mid.c, &end.c),
            d: f(&self.d, &mid.d, &end.d),
            // The Coulomb sign does not interpolate: that of the nearer end.
            f: Vector4::from_fn(|j, _| if w < 0.5 { self.f[j] } else { end.f[j] }),
            det_jx: self.det_jx * l0 + mid.det_jx * lm + end.det_jx * l1,
            jtheta: f(&self.jtheta, &mid.jtheta, &end.jtheta),
        }
    }
}

impl Model {
    /// The path dynamics at one path point: `pose` [m, m, m, rad], `pose_s = d pose/ds`
    /// [-, -, -, rad/m], `pose_ss = d^2 pose/ds^2` [1/m, 1/m, 1/m, rad/m^2] in working mode
    /// `mode`, with mass model `mm` and friction `friction` (viscous + Coulomb; the paper's
    /// `lambda` term is not a friction law and is refused).
    ///
    /// Errors: [`Error::Unreachable`] or [`Error::Singular`] from the inverse geometry and
    /// Jacobians, [`Error::NonFinite`] for a non-finite input, [`Error::Parameter`] for
    /// `friction.lambda != 0`.
    pub fn path_point(
        &self,
        mm: &MassModel,
        friction: &Friction,
        pose: &Vector4<f64>,
        pose_s: &Vector4<f64>,
        pose_ss: &Vector4<f64>,
        mode: Mode,
    ) -> Result<PathPoint> {
        if friction.lambda != 0.0 {
            return Err(Error::Parameter {
                key: "friction.lambda",
                limb: None,
                value: friction.lambda,
                reason: "the time-optimal parameterisation takes viscous + Coulomb friction only",
            });
        }
        check_finite("pose_s", pose_s.as_slice())?;
        check_finite("pose_ss", pose_ss.as_slice())?;
        let cfg = Configuration::at_pose(self, pose, mode)?;
        let (theta, jac) = (*cfg.theta(), cfg.jacobians());
        // theta' and theta'' are the joint rate and acceleration of the motion s(t) = t.
        let theta_s = (jac.jx * pose_s).component_div(&jac.jtheta);
        let beta = self.bias(cfg.geometry(), &theta_s, pose_s);
        let theta_ss = (jac.jx * pose_ss - beta).component_div(&jac.jtheta);
        let terms = self.dynamics_terms(mm, &cfg, &theta_s);
        let a = terms.m * theta_s;
        let b = terms.m * theta_ss + terms.c;
        let d = Vector4::from_fn(|i, _| friction.viscous[i] * theta_s[i]);
        let f = Vector4::from_fn(|i, _| {
            if theta_s[i] == 0.0 || friction.coulomb[i] == 0.0 {
                0.0
            } else {
                friction.coulomb[i] * theta_s[i].signum()
            }
        });
        Ok(PathPoint {
            theta,
            theta_s,
            theta_ss,
            a,
            b,
            c: terms.g,
            d,
            f,
            det_jx: jac.det_jx,
            jtheta: jac.jtheta,
        })
    }
}

/// Limits of a time-optimal parameterisation, per joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToppLimits {
    /// `|tau_i| <= torque_i` [N m] (finite, > 0).
    pub torque: Vector4<f64>,
    /// `|theta_dot_i| <= speed_i` [rad/s] (> 0; `inf` for none).
    pub speed: Vector4<f64>,
}

impl ToppLimits {
    /// Check the limits: [`Error::Parameter`] naming `torque_limits` / `speed_limits` and the joint.
    pub fn validate(&self) -> Result<()> {
        for i in 0..N_LIMBS {
            let t = self.torque[i];
            if !(t.is_finite() && t > 0.0) {
                return Err(Error::Parameter {
                    key: "torque_limits",
                    limb: Some(i),
                    value: t,
                    reason: "must be finite and > 0 N m",
                });
            }
            let w = self.speed[i];
            if !(w > 0.0) || w.is_nan() {
                return Err(Error::Parameter {
                    key: "speed_limits",
                    limb: Some(i),
                    value: w,
                    reason: "must be > 0 rad/s (inf for none)",
                });
            }
        }
        Ok(())
    }
}

/// The time-optimal parameterisation of one path from rest (or `s_dot_start`) to rest.
///
/// On each grid interval `[s_i, s_{i+1}]` the path acceleration varies linearly in `s`, from
/// `u_start[i]` to `u_end[i]`, so `x = s_dot^2` is quadratic in `s` there; [`sample`] gives
/// `s`, `s_dot`, `s_ddot` at any time.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// The grid `s_i` [m].
    pub s: Vec<f64>,
    /// `x_i = s_dot^2` at the grid points [m^2/s^2].
    pub x: Vec<f64>,
    /// `s_ddot` at the start of each interval [m/s^2] (one fewer than the grid points).
    pub u_start: Vec<f64>,
    /// `s_ddot` at the end of each interval [m/s^2].
    pub u_end: Vec<f64>,
    /// Time at the grid points [s], from 0.
    pub t: Vec<f64>,
    /// `max |tau_i| / torque_i` over the grid points and the middle of every interval.
    pub torque_ratio: Vector4<f64>,
    /// `max |theta_dot_i| / speed_i` over the same points (0 without speed limits).
    pub speed_ratio: Vector4<f64>,
    /// Per joint, the grid interval where `torque_ratio` is reached.
    pub worst_interval: [usize; N_LIMBS],
    /// Per joint, the smallest torque limit the last pass used at a grid point (the given
    /// limits, tightened locally where the check points exceeded them) [N m].
    pub torque_used: Vector4<f64>,
    /// Number of backward/forward passes (1 if no tightening was needed).
    pub passes: usize,
}

impl Profile {
    /// Duration of the motion [s].
    pub fn duration(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }

    /// `(s, s_dot, s_ddot)` [m, m/s, m/s^2] at time `time` [s] (clamped to the motion).
    /// `right`: at a grid time, take the interval that starts there (else the one that ends).
    pub fn sample(&self, time: f64, right: bool) -> (f64, f64, f64) {
        let n = self.t.len();
        let tt = time.clamp(0.0, self.duration());
        // Interval i with t_i <= tt < t_{i+1} (right) or t_i < tt <= t_{i+1} (left).
        let i = if right {
            self.t.partition_point(|&v| v <= tt)
        } else {
            self.t.partition_point(|&v| v < tt)
        }
        .clamp(1, n - 1)
            - 1;
        let ds = self.s[i + 1] - self.s[i];
        let (sg, sd, sdd) = interval_motion(
            self.x[i].max(0.0).sqrt(),
            self.u_start[i],
            (self.u_end[i] - self.u_start[i]) / ds,
            tt - self.t[i],
        );
        ((self.s[i] + sg).min(self.s[i + 1]), sd.max(0.0), sdd)
    }
}

/// Motion on one interval from speed `y` with `s_ddot = u + k sigma` (`sigma = s - s_i`):
/// `(sigma, sigma_dot, sigma_ddot)` after time `tau`. Closed form: `sigma = u C + y S`,
/// `C = (cosh(sqrt(k) tau) - 1) / k`, `S = sinh(sqrt(k) tau) / sqrt(k)` (their analytic
/// continuation for `k < 0`, a series for small `k tau^2`).
#[inline]
fn interval_motion(y: f64, u: f64, k: f64, tau: f64) -> (f64, f64, f64) {
    let z = k * tau * tau;
    let (c, sh, ch) = if z.abs() < 1e-3 {
        let t2 = tau * tau;
        (
            t2 * (0.5 + z * (1.0 / 24.0 + z / 720.0)),
            tau * (1.0 + z * (1.0 / 6.0 + z / 120.0)),
            1.0 + z * (0.5 + z / 24.0),
        )
    } else if k > 0.0 {
        let w = k.sqrt();
        let (e_s, e_c) = ((w * tau).sinh(), (w * tau).cosh());
        ((e_c - 1.0) / k, e_s / w, e_c)
    } else {
        let w = (-k).sqrt();
        let (e_s, e_c) = (w * tau).sin_cos();
        ((1.0 - e_c) / (-k), e_s / w, e_c)
    };
    let sigma = u * c + y * sh;
    (sigma, u * sh + y * ch, u + k * sigma)
}

/// Time to cover `ds` from speed `y` with `s_ddot = u + k sigma`, arriving at speed `z` with
/// `s_ddot = u_end`. Solved from the slower end (the reversed motion starts at `z` with
/// `s_ddot = -u_end + k sigma`), so the far end is crossed at speed and Newton converges.
fn interval_time(y: f64, z: f64, u: f64, u_end: f64, k: f64, ds: f64) -> Option<f64> {
    if !(y + z > 0.0) {
        return None;
    }
    let (y, z, u) = if y < z { (y, z, u) } else { (z, y, -u_end) };
    let guess = 2.0 * ds / (y + z);
    let (mut lo, mut hi) = (0.0, guess);
    let mut grow = 0;
    while interval_motion(y, u, k, hi).0 < ds {
        lo = hi;
        hi *= 2.0;
        grow += 1;
        if grow > 60 {
            return None;
        }
    }
    let mut tau = guess.max(lo).min(hi);
    for _ in 0..100 {
        let (sg, sd, _) = interval_motion(y, u, k, tau);
        let f = sg - ds;
        if f < 0.0 {
            lo = tau;
        } else {
            hi = tau;
        }
        let mut next = if sd > 0.0 { tau - f / sd } else { f64::NAN };
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - tau).abs() <= 1e-15 * tau || hi - lo <= 1e-15 * hi {
            return Some(next);
        }
        tau = next;
    }
    Some(tau)
}

/// Largest speed [m/s] considered when nothing else bounds `s_dot`.
const Y_CAP: f64 = 1e6;
/// Most passes of [`time_optimal`] (the first plus tightenings).
const MAX_PASSES: usize = 8;

/// `q(y) = p2 y^2 + p1 y + p0`; a constraint is `q(y) <= 0`.
#[derive(Clone, Copy, Debug, Default)]
struct Quad {
    p2: f64,
    p1: f64,
    p0: f64,
}

impl Quad {
    #[inline]
    fn eval(&self, y: f64) -> f64 {
        (self.p2 * y + self.p1) * y + self.p0
    }
    #[inline]
    fn scale(&self, y: f64) -> f64 {
        (self.p2 * y * y).abs() + (self.p1 * y).abs() + self.p0.abs()
    }
    #[inline]
    fn sub(&self, o: &Quad) -> Quad {
        Quad {
            p2: self.p2 - o.p2,
            p1: self.p1 - o.p1,
            p0: self.p0 - o.p0,
        }
    }
    /// `y^2 + h q(y) - c`.
    #[inline]
    fn step(&self, h: f64, c: f64) -> Quad {
        Quad {
            p2: 1.0 + h * self.p2,
            p1: h * self.p1,
            p0: h * self.p0 - c,
        }
    }
    #[inline]
    fn neg(&self) -> Quad {
        Quad {
            p2: -self.p2,
            p1: -self.p1,
            p0: -self.p0,
        }
    }
    /// Real roots (0, 1 or 2), written into `out`; returns how many.
    fn roots(&self, out: &mut [f64; 2]) -> usize {
        let (a, b, c) = (self.p2, self.p1, self.p0);
        let big = a.abs().max(b.abs()).max(c.abs());
        if big == 0.0 {
            return 0;
        }
        if a.abs() <= 1e-14 * big {
            if b == 0.0 {
                return 0;
            }
            out[0] = -c / b;
            return 1;
        }
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            return 0;
        }
        let sq = disc.sqrt();
        // Stable form: q = -(b + sign(b) sq) / 2, roots q/a and c/q.
        let q = -0.5 * (b + if b >= 0.0 { sq } else { -sq });
        out[0] = q / a;
        if q != 0.0 {
            out[1] = c / q;
            2
        } else {
            1
        }
    }
}

/// Most quadratic constraints of one stage.
const MAX_G: usize = N_LIMBS * (N_LIMBS - 1) + 2 * N_LIMBS + 4 * N_LIMBS;

/// The constraints of one grid point: bounds on `u = s_ddot` there as quadratics in
/// `y = s_dot` (each joint's torque limits), constraints on `y` alone (joints without control
/// authority), and the speed bound.
#[derive(Clone, Copy, Debug)]
struct Stage {
    lower: [Quad; N_LIMBS],
    upper: [Quad; N_LIMBS],
    n_u: usize,
    pure: [Quad; 2 * N_LIMBS],
    n_pure: usize,
    y_max: f64,
}

impl Stage {
    fn new(p: &PathPoint, torque: &Vector4<f64>, speed: &Vector4<f64>) -> Stage {
        let mut st = Stage {
            lower: [Quad::default(); N_LIMBS],
            upper: [Quad::default(); N_LIMBS],
            n_u: 0,
            pure: [Quad::default(); 2 * N_LIMBS],
            n_pure: 0,
            y_max: Y_CAP,
        };
        let a_big = p.a.amax();
        for j in 0..N_LIMBS {
            let (a, b, d) = (p.a[j], p.b[j], p.d[j]);
            let c_hi = p.c[j] + p.f[j].max(0.0);
            let c_lo = p.c[j] + p.f[j].min(0.0);
            // a u <= r_hi(y) = T - c_hi - b y^2 - d y;  a u >= r_lo(y) = -T - c_lo - b y^2 - d y.
            let r_hi = Quad {
                p2: -b,
                p1: -d,
                p0: torque[j] - c_hi,
            };
            let r_lo = Quad {
                p2: -b,
                p1: -d,
                p0: -torque[j] - c_lo,
            };
            if a.abs() > 1e-10 * a_big && a != 0.0 {
                let (hi, lo) = if a > 0.0 { (r_hi, r_lo) } else { (r_lo, r_hi) };
                let inv = 1.0 / a;
                st.upper[st.n_u] = Quad {
                    p2: hi.p2 * inv,
                    p1: hi.p1 * inv,
                    p0: hi.p0 * inv,
                };
                st.lower[st.n_u] = Quad {
                    p2: lo.p2 * inv,
                    p1: lo.p1 * inv,
                    p0: lo.p0 * inv,
                };
                st.n_u += 1;
            } else {
                // No control authority on this joint here: r_lo(y) <= 0 <= r_hi(y).
                st.pure[st.n_pure] = r_lo;
                st.pure[st.n_pure + 1] = r_hi.neg();
                st.n_pure += 2;
            }
            let w = p.theta_s[j].abs();
            if w > 0.0 && speed[j].is_finite() {
                st.y_max = st.y_max.min(speed[j] / w);
            }
        }
        st
    }

    /// Bounds `[L(y), U(y)]` on `u` at speed `y` (infinite without control authority).
    #[inline]
    fn u_bounds(&self, y: f64) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..self.n_u {
            lo = lo.max(self.lower[k].eval(y));
            hi = hi.min(self.upper[k].eval(y));
        }
        (lo, hi)
    }

    /// "`y` is admissible here": `L(y) <= U(y)` and the constraints on `y` alone.
    fn admissible_set(&self, out: &mut [Quad; MAX_G], mut n: usize) -> usize {
        for j in 0..self.n_u {
            for k in 0..self.n_u {
                if j != k {
                    out[n] = self.lower[j].sub(&self.upper[k]);
                    n += 1;
                }
            }
        }
        for m in 0..self.n_pure {
            out[n] = self.pure[m];
            n += 1;
        }
        n
    }

    /// `range` of `y^2 + h u` over the admissible `u` must meet `[lo, hi]`: for every bound,
    /// `y^2 + h L_j(y) <= hi` and `y^2 + h U_k(y) >= lo` (infinite ends drop out).
    fn meets(&self, h: f64, lo: f64, hi: f64, out: &mut [Quad; MAX_G], mut n: usize) -> usize {
        for j in 0..self.n_u {
            if hi.is_finite() {
                out[n] = self.lower[j].step(h, hi);
                n += 1;
            }
            if lo.is_finite() {
                out[n] = self.upper[j].step(h, lo).neg();
                n += 1;
            }
        }
        n
    }

    /// `max_{z in [lo, hi]} (z^2 - h L(z))` (`lower = true`) or `min_z (z^2 - h U(z))`: the
    /// largest and smallest `x_{i+1} - h u_{i+1}` this point offers. A max of a min of
    /// quadratics (or the reverse) is attained at an end, a vertex of one of them, or where
    /// two cross.
    fn envelope(&self, h: f64, lo: f64, hi: f64, lower: bool) -> f64 {
        if self.n_u == 0 {
            return if lower {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            };
        }
        let mut q = [Quad::default(); N_LIMBS];
        for k in 0..self.n_u {
            let b = if lower {
                &self.lower[k]
            } else {
                &self.upper[k]
            };
            q[k] = b.step(-h, 0.0);
        }
        let q = &q[..self.n_u];
        let value = |z: f64| {
            let mut v = if lower {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            };
            for qq in q {
                let e = qq.eval(z);
                v = if lower { v.min(e) } else { v.max(e) };
            }
            v
        };
        let better = |a: f64, b: f64| if lower { a > b } else { a < b };
        let mut best = value(lo);
        let consider = |z: f64, best: &mut f64| {
            if z >= lo && z <= hi && z.is_finite() {
                let v = value(z);
                if better(v, *best) {
                    *best = v;
                }
            }
        };
        consider(hi, &mut best);
        let mut r = [0.0; 2];
        for (a, qa) in q.iter().enumerate() {
            if qa.p2 != 0.0 {
                consider(-qa.p1 / (2.0 * qa.p2), &mut best);
            }
            for qb in &q[a + 1..] {
                let m = qa.sub(qb).roots(&mut r);
                for &z in &r[..m] {
                    consider(z, &mut best);
                }
            }
        }
        best
    }
}

/// Is `y` admissible for every constraint (with a relative round-off tolerance)?
#[inline]
fn admissible(g: &[Quad], y: f64) -> bool {
    g.iter().all(|q| q.eval(y) <= 1e-10 * q.scale(y) + 1e-300)
}

/// Largest (`largest = true`) or smallest admissible `y` in `[y_lo, y_hi]`. The extreme of a
/// set bounded by quadratic inequalities is an end of the range or a root of one of them:
/// start at the end and, while some constraint is violated, move to the nearest root (towards
/// the other end) of every violated one; each move lands on a root, so this ends after at
/// most as many moves as there are roots (typically one or two).
fn extreme(g: &[Quad], y_lo: f64, y_hi: f64, largest: bool) -> Option<f64> {
    let mut y = if largest { y_hi } else { y_lo };
    let mut r = [0.0; 2];
    for _ in 0..2 * g.len() + 2 {
        let mut next = y;
        let mut violated = false;
        for q in g {
            if q.eval(y) <= 1e-10 * q.scale(y) + 1e-300 {
                continue;
            }
            violated = true;
            let k = q.roots(&mut r);
            let mut target = None::<f64>;
            for &root in &r[..k] {
                if largest && root < y {
                    target = Some(target.map_or(root, |t: f64| t.max(root)));
                } else if !largest && root > y {
                    target = Some(target.map_or(root, |t: f64| t.min(root)));
                }
            }
            let t = target?;
            next = if largest { next.min(t) } else { next.max(t) };
        }
        if !violated {
            return Some(y);
        }
        if (largest && next < y_lo) || (!largest && next > y_hi) || next == y {
            return None;
        }
        y = next;
    }
    None
}

/// Where and why a stage admits no speed at all: the joint whose gravity (+ friction) load
/// exceeds its limit, else the joint whose limit conflicts with the others at rest.
fn diagnose(p: &PathPoint, torque: &Vector4<f64>, k: usize, s: f64) -> Error {
    let mut worst = (0usize, 0.0f64);
    for j in 0..N_LIMBS {
        let load = p.c[j].abs() / torque[j];
        if load > worst.1 {
            worst = (j, load);
        }
    }
    let (j, load) = worst;
    let reason = if load > 1.0 {
        "the gravity load of a joint exceeds its torque limit, and no path acceleration relieves it within the other joints' limits"
    } else {
        "no path acceleration satisfies every joint's torque limit here (the joints' limits conflict)"
    };
    Error::PathInfeasible {
        sample: At(Some(k)),
        s,
        limb: Some(j),
        needed: p.c[j].abs(),
        limit: torque[j],
        reason,
    }
}

fn speed_error(p: &PathPoint, speed: &Vector4<f64>, y: f64, k: usize, s: f64) -> Error {
    let mut j = 0;
    for i in 0..N_LIMBS {
        if (p.theta_s[i] * y).abs() / speed[i] > (p.theta_s[j] * y).abs() / speed[j] {
            j = i;
        }
    }
    Error::PathInfeasible {
        sample: At(Some(k)),
        s,
        limb: Some(j),
        needed: (p.theta_s[j] * y).abs(),
        limit: speed[j],
        reason: "the end speed asks a joint speed [rad/s] beyond its limit",
    }
}

/// Scratch of one solve: the stages and the controllable sets (in `s_dot`).
struct Work {
    stages: Vec<Stage>,
    k_lo: Vec<f64>,
    k_hi: Vec<f64>,
}

/// One backward (controllable sets) and forward (greedy) pass of the trapezoidal scheme:
/// `x_{i+1} = x_i + ds (u_i + u'_{i})` with `u_i` admissible at `s_i` and `u'_i` at
/// `s_{i+1}` (both at the same speed as the profile there).
#[allow(clippy::too_many_arguments)]
fn solve_pass(
    s: &[f64],
    points: &[PathPoint],
    torque: &[Vector4<f64>],
    speed: &[Vector4<f64>],
    y_start: f64,
    y_end: f64,
    w: &mut Work,
    prof: &mut Profile,
) -> Result<()> {
    let n = s.len();
    w.stages.clear();
    w.stages.extend(
        points
            .iter()
            .zip(torque.iter().zip(speed))
            .map(|(p, (t, v))| Stage::new(p, t, v)),
    );
    let mut g = [Quad::default(); MAX_G];
    // Last point: y_end must be admissible there.
    let last = &w.stages[n - 1];
    let m = last.admissible_set(&mut g, 0);
    if y_end > last.y_max * (1.0 + 1e-12) {
        return Err(speed_error(
            &points[n - 1],
            &speed[n - 1],
            y_end,
            n - 1,
            s[n - 1] - s[0],
        ));
    }
    if !admissible(&g[..m], y_end) {
        return Err(diagnose(
            &points[n - 1],
            &torque[n - 1],
            n - 1,
            s[n - 1] - s[0],
        ));
    }
    w.k_lo[n - 1] = y_end;
    w.k_hi[n - 1] = y_end;
    // Backward pass: controllable sets K_i = [k_lo, k_hi] of s_dot.
    for i in (0..n - 1).rev() {
        let h = s[i + 1] - s[i];
        let next = &w.stages[i + 1];
        let top = next.envelope(h, w.k_lo[i + 1], w.k_hi[i + 1], true);
        let bottom = next.envelope(h, w.k_lo[i + 1], w.k_hi[i + 1], false);
        let st = &w.stages[i];
        let m = st.admissible_set(&mut g, 0);
        let m = st.meets(h, bottom, top, &mut g, m);
        let hi = extreme(&g[..m], 0.0, st.y_max, true);
        let lo = extreme(&g[..m], 0.0, st.y_max, false);
        match (lo, hi) {
            (Some(a), Some(b)) => {
                w.k_lo[i] = a;
                w.k_hi[i] = b;
            }
            _ => return Err(diagnose(&points[i], &torque[i], i, s[i] - s[0])),
        }
    }
    let tol = 1e-9 * w.k_hi[0].max(1e-9);
    if y_start > w.k_hi[0] + tol || y_start < w.k_lo[0] - tol {
        return Err(Error::PathInfeasible {
            sample: At(Some(0)),
            s: 0.0,
            limb: None,
            needed: y_start,
            limit: w.k_hi[0],
            reason: "the start speed s_dot [m/s] is outside the speeds from which the path can be followed",
        });
    }
    // Forward pass: the fastest admissible next speed that stays controllable.
    prof.x[0] = y_start * y_start;
    for i in 0..n - 1 {
        let h = s[i + 1] - s[i];
        let (st, next) = (&w.stages[i], &w.stages[i + 1]);
        let y = prof.x[i].max(0.0).sqrt();
        let (l0, u0) = st.u_bounds(y);
        let z = if i + 1 == n - 1 {
            y_end
        } else {
            // z^2 - h U'(z) <= x_i + h U(y) and z^2 - h L'(z) >= x_i + h L(y).
            let mut m = next.admissible_set(&mut g, 0);
            for k in 0..next.n_u {
                if u0.is_finite() {
                    g[m] = next.upper[k].step(-h, prof.x[i] + h * u0);
                    m += 1;
                }
                if l0.is_finite() {
                    g[m] = next.lower[k].step(-h, prof.x[i] + h * l0).neg();
                    m += 1;
                }
            }
            extreme(&g[..m], w.k_lo[i + 1], w.k_hi[i + 1], true).unwrap_or(w.k_lo[i + 1])
        };
        let x1 = z * z;
        let total = (x1 - prof.x[i]) / h;
        let (l1, u1) = next.u_bounds(z);
        // Split u_i + u'_i = total at the same fraction of both admissible ranges: on an
        // acceleration arc both at the upper bound, on a braking arc both at the lower.
        // Strictly inside (a switch, or riding the velocity limit), the one closest to a
        // constant s_ddot over the interval: no node-to-node zig-zag of s_ddot.
        let (lo_sum, hi_sum) = (l0 + l1, u0 + u1);
        let (mut a, mut b) = if lo_sum.is_finite() && hi_sum.is_finite() && hi_sum > lo_sum {
            let lam = ((total - lo_sum) / (hi_sum - lo_sum)).clamp(0.0, 1.0);
            if lam > 1e-6 && lam < 1.0 - 1e-6 {
                let a = (0.5 * total)
                    .max(l0.max(total - u1))
                    .min(u0.min(total - l1));
                (a, total - a)
            } else {
                (l0 + lam * (u0 - l0), l1 + lam * (u1 - l1))
            }
        } else {
            (0.5 * total, 0.5 * total)
        };
        // Keep the sum exact (round-off, clamping).
        let fix = 0.5 * (total - a - b);
        a += fix;
        b += fix;
        // x(sigma) = x_i + 2 a sigma + (b - a) sigma^2 / h must stay >= 0 inside.
        let kk = (b - a) / h;
        if kk > 0.0 && a < 0.0 {
            let sig = -a / kk;
            if sig < h && prof.x[i] + a * sig < 0.0 {
                a = 0.5 * total;
                b = a;
            }
        }
        prof.u_start[i] = a;
        prof.u_end[i] = b;
        prof.x[i + 1] = x1;
    }
    Ok(())
}

/// The time-optimal parameterisation of the path sampled at `s` (strictly increasing, at
/// least 2 points) with path dynamics `points` (one per `s`) and `mid` (one per interval, at
/// its middle `(s_i + s_{i+1}) / 2`, used to check the limits between grid points), from
/// speed `s_dot_start` to `s_dot_end` [m/s] (0: rest), within `limits`.
///
/// Errors: [`Error::Shape`] for mismatched lengths, [`Error::Parameter`] for bad limits or
/// grid, [`Error::PathInfeasible`] (with the grid point, `s` and the joint) where the path
/// cannot be followed at any speed.
pub fn time_optimal(
    s: &[f64],
    points: &[PathPoint],
    mid: &[PathPoint],
    limits: &ToppLimits,
    s_dot_start: f64,
    s_dot_end: f64,
) -> Result<Profile> {
    time_optimal_passes(
        s,
        points,
        mid,
        limits,
        s_dot_start,
        s_dot_end,
        MAX_PASSES,
        true,
    )
}

/// [`time_optimal`] with at most `max_passes` (>= 1) passes: 1 is the plain TOPP-RA
/// solve, limits enforced at the grid points only (no tightening between them). Without
/// `times` the profile's `t` stays zero (a locating solve needs only `x` and `s_ddot`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn time_optimal_passes(
    s: &[f64],
    points: &[PathPoint],
    mid: &[PathPoint],
    limits: &ToppLimits,
    s_dot_start: f64,
    s_dot_end: f64,
    max_passes: usize,
    times: bool,
) -> Result<Profile> {
    limits.validate()?;
    let n = s.len();
    if n < 2 {
        return Err(Error::Shape {
            what: "s (path grid, at least 2 points)",
            expected: 2,
            got: n,
        });
    }
    if points.len() != n {
        return Err(Error::Shape {
            what: "path points (one per grid point)",
            expected: n,
            got: points.len(),
        });
    }
    if mid.len() != n - 1 {
        return Err(Error::Shape {
            what: "mid-interval path points (one per grid interval)",
            expected: n - 1,
            got: mid.len(),
        });
    }
    for k in 0..n {
        if !s[k].is_finite() || (k > 0 && !(s[k] > s[k - 1])) {
            return Err(Error::Parameter {
                key: "s",
                limb: None,
                value: s[k],
                reason: "the path grid must be finite and strictly increasing",
            });
        }
    }
    for (key, v) in [("s_dot_start", s_dot_start), ("s_dot_end", s_dot_end)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::Parameter {
                key,
                limb: None,
                value: v,
                reason: "must be finite and >= 0 m/s",
            });
        }
    }
    let mut w = Work {
        stages: Vec::with_capacity(n),
        k_lo: vec![0.0; n],
        k_hi: vec![0.0; n],
    };
    let mut prof = Profile {
        s: s.to_vec(),
        x: vec![0.0; n],
        u_start: vec![0.0; n - 1],
        u_end: vec![0.0; n - 1],
        t: vec![0.0; n],
        torque_ratio: Vector4::zeros(),
        speed_ratio: Vector4::zeros(),
        worst_interval: [0; N_LIMBS],
        torque_used: limits.torque,
        passes: 0,
    };
    let mut torque = vec![limits.torque; n];
    let mut speed = vec![limits.speed; n];
    loop {
        prof.passes += 1;
        solve_pass(
            s,
            points,
            &torque,
            &speed,
            s_dot_start,
            s_dot_end,
            &mut w,
            &mut prof,
        )?;
        let over = check_ratios(points, mid, &mut prof, limits, &mut torque, &mut speed);
        prof.torque_used = torque.iter().fold(limits.torque, |a, t| a.inf(t));
        if !over || prof.passes >= max_passes {
            break;
        }
    }
    if !times {
        return Ok(prof);
    }
    for i in 0..n - 1 {
        let h = s[i + 1] - s[i];
        let (y, z) = (prof.x[i].max(0.0).sqrt(), prof.x[i + 1].max(0.0).sqrt());
        let k = (prof.u_end[i] - prof.u_start[i]) / h;
        match interval_time(y, z, prof.u_start[i], prof.u_end[i], k, h) {
            Some(dt) if dt.is_finite() => prof.t[i + 1] = prof.t[i] + dt,
            _ => {
                return Err(Error::PathInfeasible {
                    sample: At(Some(i)),
                    s: s[i] - s[0],
                    limb: None,
                    needed: 0.0,
                    limit: 0.0,
                    reason: "the path speed stays zero over a grid interval (no admissible acceleration from rest)",
                })
            }
        }
    }
    Ok(prof)
}

/// `max |tau_j| / torque_j` and `max |theta_dot_j| / speed_j` at both ends and the middle of
/// every interval with the profile's `s_ddot` there (Coulomb at both extremes), into `prof`.
/// Where an interval exceeds a limit, that joint's limit at both its grid points is tightened
/// by the excess (a little more, so it converges from the safe side); returns whether any did.
fn check_ratios(
    points: &[PathPoint],
    mid: &[PathPoint],
    prof: &mut Profile,
    limits: &ToppLimits,
    torque: &mut [Vector4<f64>],
    speed: &mut [Vector4<f64>],
) -> bool {
    let mut tr = Vector4::<f64>::zeros();
    let mut sr = Vector4::<f64>::zeros();
    let mut worst = [0; N_LIMBS];
    let mut over = false;
    let (tl, sl) = (&limits.torque, &limits.speed);
    for i in 0..prof.u_start.len() {
        let (a, b) = (prof.u_start[i], prof.u_end[i]);
        let h = prof.s[i + 1] - prof.s[i];
        let mut ti = Vector4::<f64>::zeros();
        let mut si = Vector4::<f64>::zeros();
        // The grid points, the middle, and the quarters (path dynamics interpolated through
        // the three: O(ds^3), far below the torque's own variation).
        let (p0, pm, p1) = (&points[i], &mid[i], &points[i + 1]);
        let q1 = p0.quadratic(pm, p1, 0.25);
        let q3 = p0.quadratic(pm, p1, 0.75);
        for (p, w) in [(p0, 0.0), (&q1, 0.25), (pm, 0.5), (&q3, 0.75), (p1, 1.0)] {
            let sig = w * h;
            let uu = a + (b - a) * w;
            let xx = prof.x[i] + 2.0 * a * sig + (b - a) / h * sig * sig;
            let y = xx.max(0.0).sqrt();
            let (t0, t1) = (p.torque(uu, y, 0.0), p.torque(uu, y, 1.0));
            for j in 0..N_LIMBS {
                ti[j] = ti[j].max(t0[j].abs().max(t1[j].abs()) / tl[j]);
                if sl[j].is_finite() {
                    si[j] = si[j].max((p.theta_s[j] * y).abs() / sl[j]);
                }
            }
        }
        for j in 0..N_LIMBS {
            if ti[j] > tr[j] {
                tr[j] = ti[j];
                worst[j] = i;
            }
            sr[j] = sr[j].max(si[j]);
            if ti[j] > 1.0 + 1e-7 {
                over = true;
                let f = 1.0 - 1.25 * (ti[j] - 1.0) / ti[j];
                torque[i][j] *= f;
                torque[i + 1][j] *= f;
            }
            if si[j] > 1.0 + 1e-7 {
                over = true;
                let f = 1.0 - 1.25 * (si[j] - 1.0) / si[j];
                speed[i][j] *= f;
                speed[i + 1][j] *= f;
            }
        }
    }
    prof.torque_ratio = tr;
    prof.speed_ratio = sr;
    prof.worst_interval = worst;
    over
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quad_roots() {
        let mut r = [0.0; 2];
        // (y - 1)(y - 3) = y^2 - 4 y + 3
        let q = Quad {
            p2: 1.0,
            p1: -4.0,
            p0: 3.0,
        };
        assert_eq!(q.roots(&mut r), 2);
        let (a, b) = (r[0].min(r[1]), r[0].max(r[1]));
        assert!((a - 1.0).abs() < 1e-15 && (b - 3.0).abs() < 1e-15);
        let lin = Quad {
            p2: 0.0,
            p1: 2.0,
            p0: -1.0,
        };
        assert_eq!(lin.roots(&mut r), 1);
        assert_eq!(r[0], 0.5);
        let none = Quad {
            p2: 1.0,
            p1: 0.0,
            p0: 1.0,
        };
        assert_eq!(none.roots(&mut r), 0);
        // Largest y with y^2 - 4 <= 0 and y - 1.5 >= 0 in [0, 10] is 2, smallest 1.5.
        let g = [
            Quad {
                p2: 1.0,
                p1: 0.0,
                p0: -4.0,
            },
            Quad {
                p2: 0.0,
                p1: -1.0,
                p0: 1.5,
            },
        ];
        assert!((extreme(&g, 0.0, 10.0, true).unwrap() - 2.0).abs() < 1e-12);
        assert!((extreme(&g, 0.0, 10.0, false).unwrap() - 1.5).abs() < 1e-12);
        assert!(extreme(&g, 0.0, 1.0, true).is_none());
    }
}
