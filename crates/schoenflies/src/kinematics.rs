//! Inverse and forward geometry, working modes (paper Eq. 1-4; DESIGN §3).
//!
//! Limb `i` (0-based here, 1-based in messages): arm frame `R_i = Rz(pan_i) Ry(tilt_i)`,
//! actuated axis `u_i = R_i e_z`, arm direction `e_i(theta) = R_i (cos theta, sin theta, 0)`,
//! elbow `B_i = A_i + b e_i`, platform joint `C_i(pose)` from the platform transmission
//! ([`crate::platform`]; for the seed's screw `C_i = p + r (cos g_i, sin g_i, 0) +
//! s_i (z0 + h phi / 2 pi) e_z`), loop constraint `|C_i - B_i| = l` (Eq. 2).

use std::f64::consts::{PI, TAU};

use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

use crate::error::{check_finite, At, Error, LimbNo, Result, SingularityKind};
pub use crate::mode::Mode;
use crate::mode::N_LIMBS;
use crate::params::RobotParams;
use crate::platform::Platform;

/// Precomputed frame of one limb.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimbFrame {
    /// `A_i` [m].
    pub a: Vector3<f64>,
    /// `R_i = Rz(pan) Ry(tilt)`.
    pub rot: Matrix3<f64>,
    /// `R_i^T`.
    pub rot_t: Matrix3<f64>,
    /// Actuated axis `u_i = R_i e_z`.
    pub u: Vector3<f64>,
}

/// The immutable robot model: parameters plus precomputed frames. Every algorithm of the core
/// takes it by reference and allocates nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model {
    pub params: RobotParams,
    pub limbs: [LimbFrame; N_LIMBS],
    /// The platform transmission: `C_i(pose)`, the `J_x` rows, the sub-platform velocities.
    pub platform: Platform,
    /// A reachable, well-conditioned pose on the vertical axis below the base centre, found at
    /// construction (proof that the geometry assembles).
    pub home: Vector4<f64>,
}

/// Positions along each loop for one configuration (`pose` and `theta` consistent).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopGeometry {
    /// Elbows `B_i` [m].
    pub elbows: [Vector3<f64>; N_LIMBS],
    /// Platform joints `C_i` [m].
    pub joints: [Vector3<f64>; N_LIMBS],
    /// Distal link vectors `n_i = C_i - B_i` [m].
    pub links: [Vector3<f64>; N_LIMBS],
    /// Elbow velocity per unit joint rate `t_i = u_i x (B_i - A_i)` [m/rad].
    pub tangents: [Vector3<f64>; N_LIMBS],
}

impl LoopGeometry {
    /// Elbow velocity `Bdot_i = theta_dot_i t_i` [m/s] of limb `i` at joint rate
    /// `theta_dot_i` [rad/s].
    #[inline(always)]
    pub fn elbow_velocity(&self, i: usize, theta_dot_i: f64) -> Vector3<f64> {
        self.tangents[i] * theta_dot_i
    }
}

/// The inverse geometry's solution of one pose as half-angle pairs, `theta_i = 2 atan2(y_i,
/// x_i)` ([`Model::half_angles`]): the sines and cosines of the angles follow without a
/// trigonometric call, the angles themselves by one `atan2` each, only where needed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct HalfAngles {
    y: Vector4<f64>,
    x: Vector4<f64>,
}

impl HalfAngles {
    /// `theta` [rad] in `(-pi, pi]`.
    #[inline(always)]
    pub(crate) fn theta(&self) -> Vector4<f64> {
        Vector4::from_fn(|i, _| wrap_half_turns(2.0 * crate::fastmath::atan2(self.y[i], self.x[i])))
    }

    /// `(sin theta, cos theta)`: `2 x y / (x^2 + y^2)` and `(x - y)(x + y) / (x^2 + y^2)`
    /// (`theta = 0` for `x = y = 0`, as `atan2(0, 0) = 0`).
    #[inline(always)]
    pub(crate) fn sin_cos(&self) -> (Vector4<f64>, Vector4<f64>) {
        let mut sin = Vector4::zeros();
        let mut cos = Vector4::repeat(1.0);
        for i in 0..N_LIMBS {
            let (y, x) = (self.y[i], self.x[i]);
            let r2 = x * x + y * y;
            if r2 > 0.0 {
                let inv = 1.0 / r2;
                sin[i] = 2.0 * x * y * inv;
                cos[i] = (x - y) * (x + y) * inv;
            }
        }
        (sin, cos)
    }
}

/// Into `(-pi, pi]`, for `a` in `[-2 pi, 2 pi]` (the range of `2 atan2`): no `fmod`.
#[inline]
fn wrap_half_turns(a: f64) -> f64 {
    if a > PI {
        a - TAU
    } else if a <= -PI {
        a + TAU
    } else {
        a
    }
}

const FK_MAX_ITERATIONS: usize = 60;

/// Largest loop-closure miss [m] for which a `(pose, theta)` pair given by a caller counts as
/// one configuration (IK and FK close the loops to about 1e-15 m).
pub const CONSISTENCY_TOLERANCE: f64 = 1e-7;

impl Model {
    /// Arm direction `e_i(theta)` (unit) in the base frame.
    #[inline]
    pub fn arm_direction(&self, i: usize, theta: f64) -> Vector3<f64> {
        let (s, c) = crate::fastmath::sin_cos(theta);
        self.arm_direction_sc(i, s, c)
    }

    /// [`Model::arm_direction`] from `sin theta`, `cos theta`: `e_i = R_i (c, s, 0)`.
    #[inline(always)]
    pub(crate) fn arm_direction_sc(&self, i: usize, s: f64, c: f64) -> Vector3<f64> {
        let r = &self.limbs[i].rot;
        Vector3::new(
            r[(0, 0)] * c + r[(0, 1)] * s,
            r[(1, 0)] * c + r[(1, 1)] * s,
            r[(2, 0)] * c + r[(2, 1)] * s,
        )
    }

    /// Elbow `B_i = A_i + b e_i(theta_i)` [m] (Eq. 1b).
    #[inline]
    pub fn elbow(&self, i: usize, theta: f64) -> Vector3<f64> {
        let (s, c) = crate::fastmath::sin_cos(theta);
        self.elbow_sc(i, s, c)
    }

    /// [`Model::elbow`] from `sin theta`, `cos theta` (the one spelling of Eq. 1b).
    #[inline(always)]
    pub(crate) fn elbow_sc(&self, i: usize, s: f64, c: f64) -> Vector3<f64> {
        self.limbs[i].a + self.params.geometry.b * self.arm_direction_sc(i, s, c)
    }

    /// Platform joint `C_i` [m] (Eq. 1c), from the platform transmission.
    #[inline]
    pub fn platform_joint(&self, i: usize, pose: &Vector4<f64>) -> Vector3<f64> {
        self.platform.joint(i, pose)
    }

    /// Inverse geometry of one limb for the platform joint `c`: Eq. 3 with DESIGN's Eq. 4, as
    /// the half-angle pair `(y, x)` with `theta = 2 atan2(y, x)`.
    #[inline(always)]
    fn limb_half_angle(
        &self,
        i: usize,
        c: &Vector3<f64>,
        plus: bool,
        pose: &Vector4<f64>,
    ) -> Result<(f64, f64)> {
        let g = &self.params.geometry;
        let lf = &self.limbs[i];
        let d = lf.rot_t * (c - lf.a);
        let ii = -2.0 * g.b * d.y;
        let jj = -2.0 * g.b * d.x;
        let kk = d.norm_squared() + g.b * g.b - g.l * g.l;
        let disc = ii * ii + jj * jj - kk * kk;
        if !(disc >= 0.0) {
            return Err(Error::Unreachable {
                limb: LimbNo(i),
                sample: At(None),
                pose: [pose[0], pose[1], pose[2], pose[3]],
                discriminant: disc,
            });
        }
        let root = if plus { disc.sqrt() } else { -disc.sqrt() };
        Ok((-ii + root, kk - jj))
    }

    /// Inverse geometry: joint angles `theta` [rad] of `pose = (x, y, z, phi)` [m, m, m, rad]
    /// in working mode `mode` (Eq. 3). Angles are in `(-pi, pi]`.
    pub fn inverse_kinematics(&self, pose: &Vector4<f64>, mode: Mode) -> Result<Vector4<f64>> {
        Ok(self.half_angles(pose, mode)?.theta())
    }

    /// Inverse geometry as half-angle pairs ([`HalfAngles`]).
    #[inline(always)]
    pub(crate) fn half_angles(&self, pose: &Vector4<f64>, mode: Mode) -> Result<HalfAngles> {
        check_finite("pose", pose.as_slice())?;
        let mut h = HalfAngles {
            y: Vector4::zeros(),
            x: Vector4::zeros(),
        };
        for i in 0..N_LIMBS {
            let c = self.platform_joint(i, pose);
            (h.y[i], h.x[i]) = self.limb_half_angle(i, &c, mode.0[i], pose)?;
        }
        Ok(h)
    }

    /// Positions of every loop for a consistent `(pose, theta)`.
    #[inline]
    pub fn loop_geometry(&self, pose: &Vector4<f64>, theta: &Vector4<f64>) -> LoopGeometry {
        self.loop_geometry_of(pose, theta).0
    }

    /// [`Model::loop_geometry`] and `sin theta`.
    #[inline(always)]
    pub(crate) fn loop_geometry_of(
        &self,
        pose: &Vector4<f64>,
        theta: &Vector4<f64>,
    ) -> (LoopGeometry, Vector4<f64>) {
        let (s, c) = crate::fastmath::sin_cos4(&[theta[0], theta[1], theta[2], theta[3]]);
        let (sin, cos) = (Vector4::from(s), Vector4::from(c));
        (self.loop_geometry_sc(pose, &sin, &cos), sin)
    }

    /// [`Model::loop_geometry`] from the sines and cosines of the joint angles.
    #[inline(always)]
    pub(crate) fn loop_geometry_sc(
        &self,
        pose: &Vector4<f64>,
        sin: &Vector4<f64>,
        cos: &Vector4<f64>,
    ) -> LoopGeometry {
        let b = self.params.geometry.b;
        let mut geo = LoopGeometry {
            elbows: [Vector3::zeros(); N_LIMBS],
            joints: [Vector3::zeros(); N_LIMBS],
            links: [Vector3::zeros(); N_LIMBS],
            tangents: [Vector3::zeros(); N_LIMBS],
        };
        for i in 0..N_LIMBS {
            let (s, c) = (sin[i], cos[i]);
            let bi = self.elbow_sc(i, s, c);
            let ci = self.platform_joint(i, pose);
            geo.elbows[i] = bi;
            geo.joints[i] = ci;
            geo.links[i] = ci - bi;
            // t_i = dB_i/dtheta_i = b u_i x e_i = b R_i (-s, c, 0) = b e_i(theta_i + pi/2).
            geo.tangents[i] = b * self.arm_direction_sc(i, c, -s);
        }
        geo
    }

    /// `J_x` (Eq. 6a, 7a): row `i` is [`Platform::jx_row`],
    /// `(n_i^T, s_i lead n_i . axis)`.
    #[inline(always)]
    pub fn jx(&self, geo: &LoopGeometry) -> Matrix4<f64> {
        let mut jx = Matrix4::zeros();
        for i in 0..N_LIMBS {
            let row = self.platform.jx_row(i, &geo.links[i]);
            for c in 0..4 {
                jx[(i, c)] = row[c];
            }
        }
        jx
    }

    /// Dimensionless singularity measures used by the checks:
    /// `(det(J_x diag(1,1,1,1/L)) / l^4, min_i |J_theta,ii| / (b l))`.
    #[inline]
    pub fn normalized_measures(&self, jx: &Matrix4<f64>, geo: &LoopGeometry) -> (f64, f64) {
        let g = &self.params.geometry;
        let big_l = self.params.singularity.characteristic_length;
        let l2 = g.l * g.l;
        let det_n = jx.determinant() / (l2 * l2 * big_l);
        let mut serial = f64::INFINITY;
        for i in 0..N_LIMBS {
            serial = serial.min((geo.links[i].dot(&geo.tangents[i])).abs() / (g.b * g.l));
        }
        (det_n, serial)
    }

    /// Check that `pose` and `theta` are one configuration: both finite and every loop
    /// closed, `abs(abs(C_i - B_i) - l) <= CONSISTENCY_TOLERANCE` (independent of the working
    /// mode). [`Error::Inconsistent`] names the first limb that is not.
    pub fn check_consistent(&self, pose: &Vector4<f64>, theta: &Vector4<f64>) -> Result<()> {
        check_finite("pose", pose.as_slice())?;
        check_finite("theta", theta.as_slice())?;
        let l = self.params.geometry.l;
        for i in 0..N_LIMBS {
            let miss = ((self.platform_joint(i, pose) - self.elbow(i, theta[i])).norm() - l).abs();
            if !(miss <= CONSISTENCY_TOLERANCE) {
                return Err(Error::Inconsistent {
                    limb: LimbNo(i),
                    sample: At(None),
                    difference: miss,
                });
            }
        }
        Ok(())
    }

    /// Geometric working mode of a consistent `(pose, theta)` (see [`Mode`]).
    pub fn mode_of(&self, geo: &LoopGeometry) -> Mode {
        Mode(core::array::from_fn(|i| {
            let lf = &self.limbs[i];
            lf.u.dot(&(geo.joints[i] - lf.a).cross(&(geo.elbows[i] - lf.a))) > 0.0
        }))
    }

    /// A start for forward geometry: each sub-platform centred under its limbs' elbows,
    /// distal links hanging down (the assembly mode of a pick-and-place robot); `phi` from
    /// the two centres' separation along the transmission axis.
    fn fk_start(&self, elbows: &[Vector3<f64>; N_LIMBS]) -> Vector4<f64> {
        let l = self.params.geometry.l;
        let pf = &self.platform;
        // Horizontal centre of each sub-platform: the mean of its limbs' elbows minus offsets.
        let mut xy = [nalgebra::Vector2::zeros(); 2];
        let mut n = [0.0; 2];
        for i in 0..N_LIMBS {
            let k = (pf.slider[i] > 0.0) as usize;
            xy[k] += (elbows[i] - pf.attach[i]).xy();
            n[k] += 1.0;
        }
        let mut centre = [Vector3::zeros(); 2];
        for k in 0..2 {
            xy[k] /= n[k];
        }
        for i in 0..N_LIMBS {
            let k = (pf.slider[i] > 0.0) as usize;
            let dh = (xy[k] + pf.attach[i].xy() - elbows[i].xy()).norm();
            let drop = (l * l - dh * dh).max(0.25 * l * l).sqrt();
            centre[k] += Vector3::new(xy[k].x, xy[k].y, elbows[i].z - drop) / n[k];
        }
        let w = (centre[1] - centre[0]).dot(&pf.axis);
        let phi = pf.phi_of_travel(w);
        // Off the axis both sub-platforms sit where the carrier is: average the two estimates.
        let p = 0.5 * (centre[0] + centre[1] - w * pf.axis);
        Vector4::new(p.x, p.y, p.z, phi)
    }

    #[inline]
    fn loop_residual(&self, elbows: &[Vector3<f64>; N_LIMBS], pose: &Vector4<f64>) -> Vector4<f64> {
        let l2 = self.params.geometry.l * self.params.geometry.l;
        Vector4::from_fn(|i, _| (self.platform_joint(i, pose) - elbows[i]).norm_squared() - l2)
    }

    /// Forward geometry: the pose [m, m, m, rad] of joint angles `theta` [rad], by damped Newton
    /// on the loop constraints (Eq. 2) from `guess` or from a start with the links hanging below
    /// the elbows. The result is checked: converged, non-singular and in working mode `mode`.
    ///
    /// Without a guess, the start is tried first; if Newton fails from it, or lands in the
    /// wrong working mode or outside `[phi_min, phi_max]` (another assembly of the
    /// transmission), the same start with `phi` at 0, 50 % and 90 % of each limit is tried, and
    /// the first assembly in the working mode within the limits is returned (else the
    /// first start's result).
    pub fn forward_kinematics(
        &self,
        theta: &Vector4<f64>,
        guess: Option<&Vector4<f64>>,
        mode: Mode,
    ) -> Result<Vector4<f64>> {
        check_finite("theta", theta.as_slice())?;
        if let Some(g) = guess {
            check_finite("guess", g.as_slice())?;
        }
        let elbows: [Vector3<f64>; N_LIMBS] = core::array::from_fn(|i| self.elbow(i, theta[i]));
        if let Some(g) = guess {
            return self.fk_newton(theta, &elbows, *g, mode);
        }
        let start = self.fk_start(&elbows);
        let first = self.fk_newton(theta, &elbows, start, mode);
        if matches!(first, Ok(x) if self.platform.phi_within_limits(x[3])) {
            return first;
        }
        let pf = &self.platform;
        for f in [0.0, 0.5, -0.5, 0.9, -0.9] {
            let phi = if f >= 0.0 {
                f * pf.phi_max
            } else {
                -f * pf.phi_min
            };
            let s = Vector4::new(start[0], start[1], start[2], phi);
            if let Ok(x) = self.fk_newton(theta, &elbows, s, mode) {
                if pf.phi_within_limits(x[3]) {
                    return Ok(x);
                }
            }
        }
        first
    }

    /// Damped Newton on the loop constraints from `x`, then the checks of
    /// [`Model::forward_kinematics`].
    fn fk_newton(
        &self,
        theta: &Vector4<f64>,
        elbows: &[Vector3<f64>; N_LIMBS],
        mut x: Vector4<f64>,
        mode: Mode,
    ) -> Result<Vector4<f64>> {
        let geo_l = self.params.geometry.l;
        let tol = 1e-14 * geo_l * geo_l;
        let mut f = self.loop_residual(elbows, &x);
        let mut fnorm = f.amax();
        let mut iterations = 0;
        while fnorm > tol {
            if iterations == FK_MAX_ITERATIONS {
                return Err(Error::NoConvergence {
                    iterations,
                    residual: fnorm,
                    sample: At(None),
                    theta: [theta[0], theta[1], theta[2], theta[3]],
                });
            }
            iterations += 1;
            let mut jac = Matrix4::zeros();
            for i in 0..N_LIMBS {
                let row = self
                    .platform
                    .jx_row(i, &(self.platform_joint(i, &x) - elbows[i]));
                for c in 0..4 {
                    jac[(i, c)] = 2.0 * row[c];
                }
            }
            // The Newton step by the adjugate (one division; Newton corrects its rounding).
            let (adj, det) = crate::fastmath::adjugate_det(&jac);
            let dx = adj * (-f) * (1.0 / det);
            if det == 0.0 || !dx.iter().all(|v| v.is_finite()) {
                return Err(Error::NoConvergence {
                    iterations,
                    residual: fnorm,
                    sample: At(None),
                    theta: [theta[0], theta[1], theta[2], theta[3]],
                });
            }
            // Backtracking on the max-norm of the residual.
            let mut step = 1.0;
            loop {
                let xn = x + step * dx;
                let fn_ = self.loop_residual(elbows, &xn);
                let nn = fn_.amax();
                if nn < fnorm || step < 1e-6 {
                    x = xn;
                    f = fn_;
                    fnorm = nn;
                    break;
                }
                step *= 0.5;
            }
            if !fnorm.is_finite() {
                break;
            }
        }
        if !fnorm.is_finite() {
            return Err(Error::NoConvergence {
                iterations,
                residual: fnorm,
                sample: At(None),
                theta: [theta[0], theta[1], theta[2], theta[3]],
            });
        }
        let geo = self.loop_geometry(&x, theta);
        let jx = self.jx(&geo);
        self.check_singular(&jx, &geo, &x)?;
        let found = self.mode_of(&geo);
        for i in 0..N_LIMBS {
            if found.0[i] != mode.0[i] {
                return Err(Error::WrongMode {
                    limb: LimbNo(i),
                    sample: At(None),
                    mode,
                });
            }
        }
        Ok(x)
    }

    /// `SingularityError` if `J_x` or `J_theta` is past its threshold (DESIGN §4).
    #[inline]
    pub fn check_singular(
        &self,
        jx: &Matrix4<f64>,
        geo: &LoopGeometry,
        pose: &Vector4<f64>,
    ) -> Result<()> {
        self.check_singular_det(crate::fastmath::det4(jx), geo, pose)
    }

    /// [`Model::check_singular`] with `det J_x` already computed.
    #[inline(always)]
    pub fn check_singular_det(
        &self,
        det_jx: f64,
        geo: &LoopGeometry,
        pose: &Vector4<f64>,
    ) -> Result<()> {
        let jtheta = Vector4::from_fn(|i, _| geo.links[i].dot(&geo.tangents[i]));
        self.check_singular_parts(det_jx, &jtheta, pose)
    }

    /// [`Model::check_singular`] from `det J_x` and the diagonal of `J_theta`.
    #[inline(always)]
    pub(crate) fn check_singular_parts(
        &self,
        det_jx: f64,
        jtheta: &Vector4<f64>,
        pose: &Vector4<f64>,
    ) -> Result<()> {
        let sp = &self.params.singularity;
        let g = &self.params.geometry;
        // The normalised measures against their thresholds without a division (the check runs
        // at every configuration): |J_theta,ii| > serial b l, |det J_x| > parallel l^4 L.
        let l2 = g.l * g.l;
        let serial_min = sp.serial_threshold * (g.b * g.l);
        let det_min = sp.parallel_threshold * (l2 * l2 * sp.characteristic_length);
        let serial_ok = jtheta.iter().all(|v| v.abs() > serial_min);
        if serial_ok && det_jx.abs() > det_min {
            return Ok(());
        }
        Err(self.singular_error(det_jx, jtheta, pose))
    }

    /// The error of [`Model::check_singular_parts`] (out of line: the hot path only compares).
    #[cold]
    #[inline(never)]
    fn singular_error(&self, det_jx: f64, jtheta: &Vector4<f64>, pose: &Vector4<f64>) -> Error {
        let sp = &self.params.singularity;
        let g = &self.params.geometry;
        let l2 = g.l * g.l;
        let det_n = (det_jx / (l2 * l2 * sp.characteristic_length)).abs();
        let pose_a = [pose[0], pose[1], pose[2], pose[3]];
        // The limb that failed the hot path's comparison (the same product), its measure.
        let serial_min = sp.serial_threshold * (g.b * g.l);
        for i in 0..N_LIMBS {
            let m = jtheta[i].abs() / (g.b * g.l);
            if !(jtheta[i].abs() > serial_min) {
                return Error::Singular {
                    kind: SingularityKind::Serial,
                    limb: Some(i),
                    measure: m,
                    threshold: sp.serial_threshold,
                    sample: At(None),
                    pose: pose_a,
                };
            }
        }
        Error::Singular {
            kind: SingularityKind::Parallel,
            limb: None,
            measure: det_n,
            threshold: sp.parallel_threshold,
            sample: At(None),
            pose: pose_a,
        }
    }
}

/// Limb pairs (0-based) of [`Model::arm_distances`].
pub const ARM_PAIRS: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

impl Model {
    /// Shortest distance between the proximal-arm segments `A_i B_i` of each pair in
    /// [`ARM_PAIRS`] [m]. Arms that share a plane of motion (1 and 4, 2 and 3 in the prototype)
    /// cross when it is zero; any pair collides when it is below `limits.arm_clearance`.
    pub fn arm_distances(&self, theta: &Vector4<f64>) -> [f64; 6] {
        let elbows: [Vector3<f64>; N_LIMBS] = core::array::from_fn(|i| self.elbow(i, theta[i]));
        ARM_PAIRS.map(|(i, j)| {
            segment_distance(&self.limbs[i].a, &elbows[i], &self.limbs[j].a, &elbows[j])
        })
    }
}

/// Shortest distance between segments `p0-p1` and `q0-q1` [m].
pub fn segment_distance(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
) -> f64 {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    let (s, t);
    if a <= f64::EPSILON && e <= f64::EPSILON {
        return r.norm();
    }
    if a <= f64::EPSILON {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= f64::EPSILON {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > 1e-300 {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Model {
        Model::new(RobotParams::prototype()).unwrap()
    }

    /// `loop_geometry` through `elbow_sc`/`arm_direction_sc` is bit for bit the former inline
    /// spelling of `B_i` and `t_i` (kept here as the reference).
    #[test]
    fn loop_geometry_is_bitwise_the_inline_spelling() {
        let m = model();
        let pose = m.home + Vector4::new(0.02, -0.03, 0.01, 0.7);
        let theta = m.inverse_kinematics(&pose, m.params.mode).unwrap();
        let geo = m.loop_geometry(&pose, &theta);
        let b = m.params.geometry.b;
        for i in 0..N_LIMBS {
            let (s, c) = crate::fastmath::sin_cos(theta[i]);
            let r = &m.limbs[i].rot;
            let (r0, r1) = (r.column(0), r.column(1));
            let e = Vector3::new(
                r0.x * c + r1.x * s,
                r0.y * c + r1.y * s,
                r0.z * c + r1.z * s,
            );
            let t = Vector3::new(
                b * (r1.x * c - r0.x * s),
                b * (r1.y * c - r0.y * s),
                b * (r1.z * c - r0.z * s),
            );
            assert_eq!(geo.elbows[i], m.limbs[i].a + b * e);
            assert_eq!(geo.tangents[i], t);
        }
    }

    #[test]
    fn mode_strings_round_trip() {
        for m in Mode::all() {
            let s = m.to_string();
            assert_eq!(s.parse::<Mode>().unwrap(), m);
            assert_eq!(Mode::from_index(m.index()), m);
        }
        assert!("++-".parse::<Mode>().is_err());
        assert!("++-x".parse::<Mode>().is_err());
        assert_eq!(Mode::PROTOTYPE.to_string(), "-+-+");
    }

    #[test]
    fn ik_satisfies_loop_constraints_in_every_mode() {
        let m = model();
        let pose = Vector4::new(0.05, -0.02, m.home[2] + 0.03, 0.4);
        for mode in Mode::all() {
            let th = m.inverse_kinematics(&pose, mode).unwrap();
            let geo = m.loop_geometry(&pose, &th);
            for i in 0..N_LIMBS {
                assert!((geo.links[i].norm() - m.params.geometry.l).abs() < 1e-12);
            }
            assert_eq!(m.mode_of(&geo), mode);
        }
    }

    #[test]
    fn fk_inverts_ik() {
        let m = model();
        let pose = Vector4::new(0.1, 0.03, m.home[2] - 0.05, -0.7);
        let th = m.inverse_kinematics(&pose, m.params.mode).unwrap();
        let back = m.forward_kinematics(&th, None, m.params.mode).unwrap();
        assert!((back - pose).amax() < 1e-10, "{back} vs {pose}");
    }

    #[test]
    fn unreachable_names_the_limb() {
        let m = model();
        let pose = Vector4::new(0.0, 0.0, -5.0, 0.0);
        let e = m.inverse_kinematics(&pose, m.params.mode).unwrap_err();
        assert!(matches!(e, Error::Unreachable { .. }));
        assert!(e.to_string().contains("limb 1"), "{e}");
        let e = m
            .inverse_kinematics(&Vector4::new(0.0, f64::NAN, -0.5, 0.0), m.params.mode)
            .unwrap_err();
        assert!(matches!(e, Error::NonFinite { component: 1, .. }));
    }

    #[test]
    fn segment_distance_cases() {
        let o = Vector3::zeros();
        let x = Vector3::new(1.0, 0.0, 0.0);
        let q0 = Vector3::new(0.5, -1.0, 0.3);
        let q1 = Vector3::new(0.5, 1.0, 0.3);
        assert!((segment_distance(&o, &x, &q0, &q1) - 0.3).abs() < 1e-15);
        let q0 = Vector3::new(2.0, 0.0, 0.0);
        let q1 = Vector3::new(3.0, 0.0, 0.0);
        assert!((segment_distance(&o, &x, &q0, &q1) - 1.0).abs() < 1e-15);
    }
}
