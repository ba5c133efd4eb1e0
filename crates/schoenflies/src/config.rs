//! One configuration of the robot (Pinocchio's Model/Data idea: the [`Model`] is immutable,
//! a [`Configuration`] is what one state computes from it): pose, joint angles, loop geometry
//! and Jacobians, built once and consistent by construction. Dynamics and control take it
//! instead of loose `(pose, theta)` pairs.
//!
//! And the one answer to "can the robot be at this pose?": [`Model::usable`] (and its batch
//! [`Model::usable_batch`], which also checks the joint-angle jump between consecutive
//! samples), used by the home search, the workspace map and the trajectory check.

use std::f64::consts::{PI, TAU};

use nalgebra::Vector4;

use crate::error::{check_finite, Result};
use crate::jacobian::Jacobians;
use crate::kinematics::{LoopGeometry, Model, ARM_PAIRS};
use crate::mode::{Mode, N_LIMBS};

/// Pose, joint angles, loop geometry and Jacobians of one configuration. The fields are
/// private: a `Configuration` can only be built by the constructors below, so its parts
/// always belong together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Configuration {
    pose: Vector4<f64>,
    theta: Vector4<f64>,
    kin: Kinematics,
}

/// What the dynamics read of one configuration: the loop geometry, the Jacobians and
/// `sin theta` (friction's angle term). Part of every [`Configuration`]; on its own only inside
/// the plant, at the RK4 stages under a held torque, which no controller sees (there the
/// joint angles' `atan2` is skipped). Built from a pose by inverse geometry (or inside a
/// configuration), so its parts belong together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Kinematics {
    pub(crate) geo: LoopGeometry,
    pub(crate) jac: Jacobians,
    pub(crate) sin_theta: Vector4<f64>,
}

impl Kinematics {
    /// At `pose` in `mode`, the sines and cosines of the joint angles from the inverse
    /// geometry's half-angle solution (no `atan2`, no trigonometric call).
    #[inline(always)]
    pub(crate) fn at_pose(model: &Model, pose: &Vector4<f64>, mode: Mode) -> Result<Kinematics> {
        let (sin, cos) = model.half_angles(pose, mode)?.sin_cos();
        let geo = model.loop_geometry_sc(pose, &sin, &cos);
        let jac = model.jacobians_of(&geo, pose)?;
        Ok(Kinematics {
            geo,
            jac,
            sin_theta: sin,
        })
    }
}

impl Configuration {
    /// At `pose` [m, m, m, rad] in working mode `mode`: inverse geometry, loop geometry and
    /// Jacobians. `Unreachable`, `NonFinite` or `Singular` errors as the parts raise them.
    #[inline(always)]
    pub fn at_pose(model: &Model, pose: &Vector4<f64>, mode: Mode) -> Result<Configuration> {
        let theta = model.inverse_kinematics(pose, mode)?;
        Configuration::assemble(model, pose, &theta)
    }

    /// At `pose` in `mode` with the loop geometry from the inverse geometry's half-angle pair
    /// (as [`Kinematics::at_pose`]: no trigonometric call) and the angles by one `atan2`
    /// each: [`Configuration::at_pose`] to rounding, not to the last bit. The plant's state
    /// (the configuration an exact sensor hands the controller).
    #[inline(always)]
    pub(crate) fn at_pose_half_angles(
        model: &Model,
        pose: &Vector4<f64>,
        mode: Mode,
    ) -> Result<Configuration> {
        let half = model.half_angles(pose, mode)?;
        let (sin, cos) = half.sin_cos();
        let geo = model.loop_geometry_sc(pose, &sin, &cos);
        let jac = model.jacobians_of(&geo, pose)?;
        Ok(Configuration::of(pose, &half.theta(), geo, sin, jac))
    }

    /// From a `(pose, theta)` pair given by a caller, checked to be one configuration
    /// ([`Model::check_consistent`]: every loop closed, in any working mode).
    #[inline]
    pub fn new(model: &Model, pose: &Vector4<f64>, theta: &Vector4<f64>) -> Result<Configuration> {
        model.check_consistent(pose, theta)?;
        Configuration::assemble(model, pose, theta)
    }

    /// From a pair that is consistent by how it was computed (forward geometry of `theta`,
    /// inverse geometry of `pose`): no closure check, only the singularity check.
    #[inline(always)]
    pub fn from_consistent(
        model: &Model,
        pose: &Vector4<f64>,
        theta: &Vector4<f64>,
    ) -> Result<Configuration> {
        check_finite("pose", pose.as_slice())?;
        check_finite("theta", theta.as_slice())?;
        Configuration::assemble(model, pose, theta)
    }

    /// Every public constructor builds here, from its `(pose, theta)`: the loop geometry from
    /// `sin theta`, `cos theta` of the angles themselves, so that a configuration is the same to
    /// the last bit whichever of them built it.
    #[inline(always)]
    fn assemble(model: &Model, pose: &Vector4<f64>, theta: &Vector4<f64>) -> Result<Configuration> {
        let (geo, sin) = model.loop_geometry_of(pose, theta);
        let jac = model.jacobians_of(&geo, pose)?;
        Ok(Configuration::of(pose, theta, geo, sin, jac))
    }

    #[inline(always)]
    fn of(
        pose: &Vector4<f64>,
        theta: &Vector4<f64>,
        geo: LoopGeometry,
        sin_theta: Vector4<f64>,
        jac: Jacobians,
    ) -> Configuration {
        Configuration {
            pose: *pose,
            theta: *theta,
            kin: Kinematics {
                geo,
                jac,
                sin_theta,
            },
        }
    }

    /// What the dynamics read of it.
    #[inline]
    pub(crate) fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    /// Pose `(x, y, z, phi)` [m, m, m, rad].
    #[inline]
    pub fn pose(&self) -> &Vector4<f64> {
        &self.pose
    }
    /// Joint angles [rad].
    #[inline]
    pub fn theta(&self) -> &Vector4<f64> {
        &self.theta
    }
    /// Elbows, platform joints, links and tangents of every loop.
    #[inline]
    pub fn geometry(&self) -> &LoopGeometry {
        &self.kin.geo
    }
    /// `J_x`, `J_theta`, `J_x^-1`, `J`.
    #[inline]
    pub fn jacobians(&self) -> &Jacobians {
        &self.kin.jac
    }
    /// Platform velocity `J theta_dot` [m/s, rad/s] for joint rates `theta_dot` [rad/s].
    #[inline]
    pub fn pose_dot(&self, theta_dot: &Vector4<f64>) -> Vector4<f64> {
        self.kin.jac.j * theta_dot
    }
}

/// Thresholds of [`Model::usable`]. [`UsableOptions::of`] gives the robot's own.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UsableOptions {
    /// Smallest allowed normalised `abs(det J_x')` [-].
    pub parallel: f64,
    /// Smallest allowed `min_i abs(J_theta,ii) / (b l)` [-].
    pub serial: f64,
    /// Largest allowed condition number of `diag(1,1,1,L) J` [-] (infinite: not checked).
    pub condition: f64,
    /// Largest allowed joint-angle change between consecutive samples of a batch [rad]
    /// (infinite: not checked).
    pub max_jump: f64,
    /// Check `limits.theta_min/max` (the home search does not: the home pose proves that the
    /// geometry assembles, whatever limits a user sets).
    pub joint_limits: bool,
}

impl UsableOptions {
    /// The robot's singularity thresholds, no condition or jump limit.
    pub fn of(model: &Model) -> UsableOptions {
        let s = &model.params.singularity;
        UsableOptions {
            parallel: s.parallel_threshold,
            serial: s.serial_threshold,
            condition: f64::INFINITY,
            max_jump: f64::INFINITY,
            joint_limits: true,
        }
    }

    /// The singularity thresholds scaled by `factor` (a margin).
    pub fn scaled(mut self, factor: f64) -> UsableOptions {
        self.parallel *= factor;
        self.serial *= factor;
        self
    }
}

/// Why a pose is not usable (or that it is). Limbs, joints and pairs are 0-based.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    Usable,
    /// A pose component is not finite.
    NonFinite,
    /// The loop of `limb` cannot close (negative discriminant).
    Unreachable {
        limb: usize,
    },
    /// `abs(det J_x')` below the threshold (type II).
    Parallel {
        measure: f64,
    },
    /// `abs(J_theta,ii) / (b l)` of `limb` below the threshold (type I).
    Serial {
        limb: usize,
        measure: f64,
    },
    /// Condition number of `diag(1,1,1,L) J` above the threshold.
    Condition {
        measure: f64,
    },
    /// `phi` outside `[platform.phi_min, platform.phi_max]`.
    PhiLimit {
        phi: f64,
    },
    /// `theta_joint` outside `[limits.theta_min, limits.theta_max]`.
    JointLimit {
        joint: usize,
        theta: f64,
    },
    /// Proximal arms `pair` closer than `limits.arm_clearance` [m].
    ArmClearance {
        pair: (usize, usize),
        distance: f64,
    },
    /// `theta_joint` changed by `jump` [rad] since the previous sample, the change wrapped into
    /// `(-pi, pi]` (a branch change, not a motion; a continuous motion through +-pi is not a
    /// jump).
    JointJump {
        joint: usize,
        jump: f64,
    },
}

/// Every kind of [`Verdict`], indexed by [`Verdict::code`]: its name in words and what
/// [`Verdict::limb`] names for it (`"limb"`, `"joint"`, `"arm"` (the first of the pair;
/// [`Verdict::other_limb`] the second) or `""`). The bindings' one table of verdicts.
pub const VERDICT_KINDS: [(&str, &str); 10] = [
    ("usable", ""),
    ("not finite", ""),
    ("unreachable", "limb"),
    ("parallel (type II) singularity", ""),
    ("serial (type I) singularity", "limb"),
    ("ill-conditioned", ""),
    ("phi outside the platform's travel", ""),
    ("joint limit", "joint"),
    ("arms too close", "arm"),
    ("joint-angle jump", "joint"),
];

impl Verdict {
    /// The verdict's kind in words ([`VERDICT_KINDS`]).
    pub fn name(&self) -> &'static str {
        VERDICT_KINDS[self.code() as usize].0
    }

    /// The second arm of the pair of [`Verdict::ArmClearance`] (0-based), else `None`.
    pub fn other_limb(&self) -> Option<usize> {
        match *self {
            Verdict::ArmClearance { pair, .. } => Some(pair.1),
            _ => None,
        }
    }

    /// True for [`Verdict::Usable`].
    pub fn is_usable(&self) -> bool {
        matches!(self, Verdict::Usable)
    }

    /// A small integer per kind (0 = usable), for the bindings.
    pub fn code(&self) -> u8 {
        match self {
            Verdict::Usable => 0,
            Verdict::NonFinite => 1,
            Verdict::Unreachable { .. } => 2,
            Verdict::Parallel { .. } => 3,
            Verdict::Serial { .. } => 4,
            Verdict::Condition { .. } => 5,
            Verdict::PhiLimit { .. } => 6,
            Verdict::JointLimit { .. } => 7,
            Verdict::ArmClearance { .. } => 8,
            Verdict::JointJump { .. } => 9,
        }
    }

    /// The limb, joint or first arm of the pair concerned (0-based), if any.
    pub fn limb(&self) -> Option<usize> {
        match *self {
            Verdict::Unreachable { limb } | Verdict::Serial { limb, .. } => Some(limb),
            Verdict::JointLimit { joint, .. } | Verdict::JointJump { joint, .. } => Some(joint),
            Verdict::ArmClearance { pair, .. } => Some(pair.0),
            _ => None,
        }
    }

    /// The measured value behind the verdict (measure, angle [rad], distance [m]), NaN if none.
    pub fn value(&self) -> f64 {
        match *self {
            Verdict::Parallel { measure }
            | Verdict::Serial { measure, .. }
            | Verdict::Condition { measure } => measure,
            Verdict::PhiLimit { phi } => phi,
            Verdict::JointLimit { theta, .. } => theta,
            Verdict::ArmClearance { distance, .. } => distance,
            Verdict::JointJump { jump, .. } => jump,
            Verdict::Usable | Verdict::NonFinite | Verdict::Unreachable { .. } => f64::NAN,
        }
    }
}

/// Is the joint angle `theta` [rad] (inverse geometry's, in `(-pi, pi]`) within
/// `[min, max]`? Limits may lie anywhere in `[-2 pi, 2 pi]`, so the angle is also compared one
/// turn up and down (a range crossing `+-pi`, e.g. `[2.5, 3.8]`, holds `theta = -2.5`).
#[inline]
pub fn within_limits(theta: f64, min: f64, max: f64) -> bool {
    [theta, theta + TAU, theta - TAU]
        .iter()
        .any(|&t| t >= min && t <= max)
}

/// Wrap an angle difference into `(-pi, pi]`: the change of a joint angle between two
/// samples, a tracking error.
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let mut x = a % TAU;
    if x <= -PI {
        x += TAU;
    } else if x > PI {
        x -= TAU;
    }
    x
}

/// The first joint whose angle changed by more than `max_jump` [rad] from `prev` to `theta`,
/// with the change: wrapped into `(-pi, pi]`, so that `pi - 0.01 -> -pi + 0.01` is a change of
/// 0.02 rad, not of `2 pi - 0.02`.
#[inline]
fn joint_jump(prev: &Vector4<f64>, theta: &Vector4<f64>, max_jump: f64) -> Option<(usize, f64)> {
    (0..N_LIMBS)
        .map(|i| (i, wrap_angle(theta[i] - prev[i]).abs()))
        .find(|&(_, d)| !(d <= max_jump))
}

impl Model {
    /// Is `pose` usable in `mode`? Reachable, `phi` within the transmission's travel, both
    /// singularity measures above the thresholds of `opts` (which replace the robot's own,
    /// [`UsableOptions::of`], looser or stricter), the condition number below its own,
    /// every joint within its limits, no two proximal arms closer than `limits.arm_clearance`.
    /// `Ok` carries the configuration; `Err` the first failed criterion in that order.
    pub fn usable(
        &self,
        pose: &Vector4<f64>,
        mode: Mode,
        opts: &UsableOptions,
    ) -> core::result::Result<Configuration, Verdict> {
        if !pose.iter().all(|v| v.is_finite()) {
            return Err(Verdict::NonFinite);
        }
        let half = self.half_angles(pose, mode).map_err(|e| match e.limb() {
            Some(limb) => Verdict::Unreachable { limb },
            None => Verdict::NonFinite,
        })?;
        if !self.platform.phi_within_limits(pose[3]) {
            return Err(Verdict::PhiLimit { phi: pose[3] });
        }
        let theta = half.theta();
        let (geo, sin) = self.loop_geometry_of(pose, &theta);
        let jx = self.jx(&geo);
        let (det_n, _) = self.normalized_measures(&jx, &geo);
        let g = &self.params.geometry;
        for i in 0..N_LIMBS {
            let m = geo.links[i].dot(&geo.tangents[i]).abs() / (g.b * g.l);
            if !(m > opts.serial) {
                return Err(Verdict::Serial {
                    limb: i,
                    measure: m,
                });
            }
        }
        if !(det_n.abs() > opts.parallel) {
            return Err(Verdict::Parallel {
                measure: det_n.abs(),
            });
        }
        if opts.condition.is_finite() {
            let c = self.singularity_measures(&geo).j_condition;
            if !(c <= opts.condition) {
                return Err(Verdict::Condition { measure: c });
            }
        }
        let lim = &self.params.limits;
        for i in 0..N_LIMBS {
            if opts.joint_limits && !within_limits(theta[i], lim.theta_min[i], lim.theta_max[i]) {
                return Err(Verdict::JointLimit {
                    joint: i,
                    theta: theta[i],
                });
            }
        }
        let d = self.arm_distances(&theta);
        for (k, &(a, b)) in ARM_PAIRS.iter().enumerate() {
            if !(d[k] >= lim.arm_clearance) {
                return Err(Verdict::ArmClearance {
                    pair: (a, b),
                    distance: d[k],
                });
            }
        }
        // The thresholds of `opts` passed, and they are the ones that apply (looser or stricter
        // than the robot's own): `det J_x != 0` is all `J_x^-1` needs.
        let jac = self.jacobians_unchecked(&geo).ok_or(Verdict::Parallel {
            measure: det_n.abs(),
        })?;
        Ok(Configuration::of(pose, &theta, geo, sin, jac))
    }

    /// [`Model::usable`] for every pose of a batch, writing one verdict per pose into `out`
    /// (same length as `poses`), plus the joint-angle jump between consecutive usable samples
    /// against `opts.max_jump`. Returns the number of usable poses. Allocation-free.
    pub fn usable_batch(
        &self,
        poses: &[Vector4<f64>],
        mode: Mode,
        opts: &UsableOptions,
        out: &mut [Verdict],
    ) -> usize {
        debug_assert_eq!(poses.len(), out.len());
        let mut prev: Option<Vector4<f64>> = None;
        let mut n = 0;
        for (k, pose) in poses.iter().enumerate() {
            out[k] = match self.usable(pose, mode, opts) {
                Ok(cfg) => {
                    let theta = *cfg.theta();
                    let jump = prev.and_then(|p| joint_jump(&p, &theta, opts.max_jump));
                    prev = Some(theta);
                    match jump {
                        Some((joint, jump)) => Verdict::JointJump { joint, jump },
                        None => Verdict::Usable,
                    }
                }
                Err(v) => {
                    prev = None;
                    v
                }
            };
            n += out[k].is_usable() as usize;
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;
    use crate::params::RobotParams;

    #[test]
    fn the_plants_half_angle_configuration_is_at_pose_to_rounding() {
        for m in [
            Model::new(RobotParams::prototype()).unwrap(),
            Model::new(RobotParams::i4l()).unwrap(),
        ] {
            for k in 0..50 {
                let s = k as f64 / 50.0;
                let pose = m.home
                    + Vector4::new(
                        0.08 * (7.0 * s).sin(),
                        0.06 * (5.0 * s).cos(),
                        0.03 * s,
                        1.2 * s - 0.6,
                    );
                let a = Configuration::at_pose(&m, &pose, m.params.mode).unwrap();
                let b = Configuration::at_pose_half_angles(&m, &pose, m.params.mode).unwrap();
                // The same angles (one atan2 of the same pair), the rest to rounding.
                assert_eq!(a.theta(), b.theta());
                assert_eq!(a.pose(), b.pose());
                let (ja, jb) = (a.jacobians(), b.jacobians());
                assert!((ja.j - jb.j).amax() <= 1e-12 * ja.j.amax(), "{k}");
                assert!(
                    (ja.jx_inv - jb.jx_inv).amax() <= 1e-12 * ja.jx_inv.amax(),
                    "{k}"
                );
                for i in 0..N_LIMBS {
                    let (ga, gb) = (a.geometry(), b.geometry());
                    assert!((ga.elbows[i] - gb.elbows[i]).amax() <= 1e-15, "{k} {i}");
                    assert!((ga.tangents[i] - gb.tangents[i]).amax() <= 1e-15, "{k} {i}");
                }
            }
        }
    }

    #[test]
    fn configuration_parts_belong_together() {
        let m = Model::new(RobotParams::prototype()).unwrap();
        let pose = m.home + Vector4::new(0.05, -0.02, 0.01, 0.3);
        let cfg = Configuration::at_pose(&m, &pose, m.params.mode).unwrap();
        let again = Configuration::new(&m, cfg.pose(), cfg.theta()).unwrap();
        // Every constructor builds from (pose, theta): the same to the last bit.
        assert_eq!(cfg, again);
        assert_eq!(
            cfg,
            Configuration::from_consistent(&m, &pose, cfg.theta()).unwrap()
        );
        assert_eq!(
            cfg,
            m.usable(&pose, m.params.mode, &UsableOptions::of(&m))
                .unwrap()
        );
        // The plant's stage kinematics take sin/cos from the half-angle solution instead:
        // equal to rounding.
        let kin = Kinematics::at_pose(&m, &pose, m.params.mode).unwrap();
        let theta = cfg.theta();
        for i in 0..N_LIMBS {
            assert!((kin.sin_theta[i] - theta[i].sin()).abs() < 1e-15);
            assert!((kin.geo.elbows[i] - cfg.geometry().elbows[i]).amax() < 1e-15);
            assert!((kin.geo.tangents[i] - cfg.geometry().tangents[i]).amax() < 1e-15);
        }
        assert!((kin.jac.j - cfg.jacobians().j).amax() < 1e-12);
        assert!((kin.jac.jx_inv - cfg.jacobians().jx_inv).amax() < 1e-10);
        let mut bad = *cfg.theta();
        bad[2] += 1e-3;
        assert!(Configuration::new(&m, &pose, &bad).is_err());
    }

    #[test]
    fn usable_names_what_fails() {
        let m = Model::new(RobotParams::prototype()).unwrap();
        let o = UsableOptions::of(&m);
        let home = m.home;
        assert!(m.usable(&home, m.params.mode, &o).is_ok());
        // Joint 2's upper limit just below its angle at home.
        let th = m.inverse_kinematics(&home, m.params.mode).unwrap();
        let mut p = m.params;
        p.limits.theta_max[1] = th[1] - 1e-3;
        let limited = Model { params: p, ..m };
        assert!(matches!(
            limited.usable(&home, m.params.mode, &o),
            Err(Verdict::JointLimit { joint: 1, .. })
        ));
        // Arms that must keep 1 m apart collide everywhere.
        let mut p = m.params;
        p.limits.arm_clearance = 1.0;
        let wide = Model { params: p, ..m };
        assert!(matches!(
            wide.usable(&home, m.params.mode, &o),
            Err(Verdict::ArmClearance { .. })
        ));
        let far = home + Vector4::new(0.0, 0.0, -2.0, 0.0);
        assert!(matches!(
            m.usable(&far, m.params.mode, &o),
            Err(Verdict::Unreachable { .. })
        ));
        let turned = home + Vector4::new(0.0, 0.0, 0.0, 4.0);
        assert!(matches!(
            m.usable(&turned, m.params.mode, &o),
            Err(Verdict::PhiLimit { .. })
        ));
        let nan = Vector4::new(f64::NAN, 0.0, 0.0, 0.0);
        assert_eq!(m.usable(&nan, m.params.mode, &o), Err(Verdict::NonFinite));
    }

    #[test]
    fn batch_flags_a_joint_jump() {
        let m = Model::new(RobotParams::prototype()).unwrap();
        let o = UsableOptions {
            max_jump: 0.05,
            ..UsableOptions::of(&m)
        };
        let poses = [
            m.home,
            m.home + Vector4::new(0.001, 0.0, 0.0, 0.0),
            m.home + Vector4::new(0.1, 0.0, 0.0, 0.0),
        ];
        let mut out = [Verdict::Usable; 3];
        assert_eq!(m.usable_batch(&poses, m.params.mode, &o, &mut out), 2);
        assert!(out[0].is_usable() && out[1].is_usable());
        assert!(matches!(out[2], Verdict::JointJump { .. }), "{:?}", out[2]);
    }

    #[test]
    fn joint_limits_across_the_wrap() {
        // A range crossing +pi holds -2.5 rad (= 3.78 rad); a range below -pi holds 2.5 rad.
        assert!(within_limits(-2.5, 2.5, 3.8));
        assert!(!within_limits(-2.0, 2.5, 3.8));
        assert!(within_limits(2.5, -3.9, -3.7));
        assert!(within_limits(0.3, -1.0, 1.0) && !within_limits(1.2, -1.0, 1.0));
        assert!(!within_limits(f64::NAN, -1.0, 1.0));
    }

    #[test]
    fn the_table_of_kinds_follows_the_codes() {
        let all = [
            Verdict::Usable,
            Verdict::NonFinite,
            Verdict::Unreachable { limb: 2 },
            Verdict::Parallel { measure: 0.0 },
            Verdict::Serial {
                limb: 1,
                measure: 0.0,
            },
            Verdict::Condition { measure: 9.0 },
            Verdict::PhiLimit { phi: 4.0 },
            Verdict::JointLimit {
                joint: 3,
                theta: 0.0,
            },
            Verdict::ArmClearance {
                pair: (0, 2),
                distance: 0.0,
            },
            Verdict::JointJump {
                joint: 1,
                jump: 1.0,
            },
        ];
        for (k, v) in all.iter().enumerate() {
            assert_eq!(v.code() as usize, k);
            // A kind that names a limb says which; the others name none.
            assert_eq!(VERDICT_KINDS[k].1.is_empty(), v.limb().is_none(), "{v:?}");
        }
        assert_eq!(all[8].limb(), Some(0));
        assert_eq!(all[8].other_limb(), Some(2));
        assert_eq!(all[7].other_limb(), None);
    }

    #[test]
    fn a_jump_through_plus_minus_pi_is_the_wrapped_change() {
        let d = 0.01;
        let prev = Vector4::new(PI - d, 0.3, -PI + d, 1.0);
        // Joint 1 crosses +pi and joint 3 crosses -pi by 2 d each: a small motion.
        let theta = Vector4::new(-PI + d, 0.3, PI - d, 1.0);
        assert_eq!(joint_jump(&prev, &theta, 0.05), None);
        assert_eq!(joint_jump(&theta, &prev, 0.05), None);
        // Beyond the limit, the wrapped change is what is reported.
        let (joint, jump) = joint_jump(&prev, &theta, 0.015).unwrap();
        assert_eq!(joint, 0);
        assert!((jump - 2.0 * d).abs() < 1e-12, "{jump}");
        // A real jump of 1 rad, with or without the wrap.
        let far = Vector4::new(PI - d, 1.3, -PI + d, 1.0);
        assert_eq!(joint_jump(&prev, &far, 0.5).map(|j| j.0), Some(1));
        let across = Vector4::new(-PI + 1.0 - d, 0.3, -PI + d, 1.0);
        let (joint, jump) = joint_jump(&prev, &across, 0.5).unwrap();
        assert_eq!(joint, 0);
        assert!((jump - 1.0).abs() < 1e-12, "{jump}");
        assert!(joint_jump(&prev, &Vector4::repeat(f64::NAN), 0.5).is_some());
    }

    #[test]
    fn the_thresholds_of_the_options_are_the_ones_that_apply() {
        // A robot whose own thresholds refuse its home: options looser than them accept it
        // (with the same configuration as the robot with its usual thresholds), options
        // from the robot refuse it, of its kind and with the measure.
        let m = Model::new(RobotParams::prototype()).unwrap();
        let mode = m.params.mode;
        let at_home = Configuration::at_pose(&m, &m.home, mode).unwrap();
        let sm = m.singularity_measures(at_home.geometry());
        for serial in [true, false] {
            let mut p = m.params;
            if serial {
                p.singularity.serial_threshold = 0.99;
            } else {
                p.singularity.parallel_threshold = 1e6;
            }
            let strict = Model { params: p, ..m };
            assert!(Configuration::at_pose(&strict, &m.home, mode).is_err());
            let loose = UsableOptions {
                serial: 1e-9,
                parallel: 1e-9,
                ..UsableOptions::of(&strict)
            };
            let cfg = strict.usable(&m.home, mode, &loose).unwrap();
            assert_eq!(cfg, at_home);
            match (
                serial,
                strict.usable(&m.home, mode, &UsableOptions::of(&strict)),
            ) {
                (true, Err(Verdict::Serial { measure, .. })) => {
                    assert!(
                        measure < 0.99 && measure >= sm.min_jtheta_normalized,
                        "{measure}"
                    )
                }
                (false, Err(Verdict::Parallel { measure })) => {
                    assert!((measure - sm.det_jx_normalized.abs()).abs() < 1e-12 * measure)
                }
                (_, other) => panic!("{serial}: {other:?}"),
            }
            // Stricter options than a lenient robot's refuse too.
            let strict_opts = UsableOptions {
                serial: 0.99,
                parallel: 1e6,
                ..UsableOptions::of(&m)
            };
            assert!(m.usable(&m.home, mode, &strict_opts).is_err());
        }
    }

    #[test]
    fn a_diagonal_split_on_a_horizontal_axis_is_named() {
        // I4L-type axis along x with limbs 1 and 3 on the slider: J_x is singular all along
        // the vertical axis; the error names limb.platform, not the lengths.
        let mut p = RobotParams::i4l();
        p.limbs[0].platform = crate::SubPlatform::Slider;
        p.limbs[1].platform = crate::SubPlatform::Carrier;
        p.limbs[2].platform = crate::SubPlatform::Slider;
        p.limbs[3].platform = crate::SubPlatform::Carrier;
        match Model::new(p) {
            Err(Error::Invalid { key, reason, .. }) => {
                assert_eq!(key, "limb.platform", "{reason}");
            }
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("a singular split built"),
        }
    }
}
