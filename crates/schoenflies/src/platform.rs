//! The platform transmission: the one place where the mobile platform is defined
//! (DESIGN §3; `docs/kinematics.md`, "Platform transmissions").
//!
//! The mobile platform is two sub-platforms that translate with `p` and never turn:
//!
//! - the **carrier**, whose centre is `p = (x, y, z)` of the pose and which carries the end
//!   effector (the end effector turns on it by `phi`);
//! - the **slider**, which travels relative to the carrier by `offset + lead phi` along a unit
//!   `axis` fixed in the base frame (`lead = h / 2 pi`, `h` the travel per end-effector turn).
//!
//! Limb `i` ends on one of them (a per-limb choice, `limb.platform`); its platform joint is
//!
//! `C_i(pose) = p + r (cos g_i, sin g_i, 0) + s_i (offset + lead phi) axis`,
//!
//! with `s_i = 1` on the slider and 0 on the carrier. Row `i` of `J_x` is
//! `(n_i^T, s_i lead n_i . axis)` with `n_i = C_i - B_i`.
//!
//! `axis = e_z` is the seed's screw pair (the Heli4-type platform: the slider is the upper
//! sub-platform, turned into the end effector's rotation by a screw of lead `h`); a horizontal
//! axis is the I4L-type platform (two parts on a prismatic joint whose relative travel a rack
//! and pinion turns into the end effector's rotation; Krut, Company and Pierrot, 2003).
//!
//! Not this transmission, and not modelled: Par4/Quattro's articulated plate (the relative
//! motion of its parts is on an arc, not a line) and H4's (revolute joints between the
//! parts). [`PlatformKind`] is the seam where they belong: a new variant with its own
//! `C_i(pose)`, `J_x` rows and sub-platform velocities; every consumer (kinematics, Jacobians,
//! dynamics, the MuJoCo export, the drawing) goes through this module.

use nalgebra::{Matrix3x4, Vector3, Vector4};

use crate::mode::N_LIMBS;

/// Which kind of platform transmission. One variant today; see the module docs for the
/// architectures that would add one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PlatformKind {
    /// Two sub-platforms on a prismatic pair along a fixed axis, geared to `phi`
    /// (screw: Heli4-type, axis vertical; rack and pinion: I4L-type, axis horizontal).
    #[default]
    Translating,
}

impl PlatformKind {
    /// Every kind, in the order of [`PlatformKind::name`]'s table.
    pub const ALL: [PlatformKind; 1] = [PlatformKind::Translating];

    /// The name used in robot files (`platform.kind`).
    pub fn name(self) -> &'static str {
        match self {
            PlatformKind::Translating => "translating",
        }
    }
}

/// Which sub-platform a limb ends on (`limb.platform`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SubPlatform {
    /// The sub-platform whose centre is `p` and which carries the end effector.
    #[default]
    Carrier,
    /// The sub-platform that travels by `offset + lead phi` along `axis` relative to the carrier.
    Slider,
}

impl SubPlatform {
    /// Both, in the order of their names in robot files.
    pub const ALL: [SubPlatform; 2] = [SubPlatform::Carrier, SubPlatform::Slider];

    /// The name used in robot files: `"carrier"` or `"slider"`.
    pub fn name(self) -> &'static str {
        match self {
            SubPlatform::Carrier => "carrier",
            SubPlatform::Slider => "slider",
        }
    }
}

/// The transmission's description (robot file section `[platform]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlatformParams {
    /// `platform.kind`: the kind of transmission.
    pub kind: PlatformKind,
    /// `platform.axis`: unit axis of the slider's travel in the base frame [-].
    pub axis: [f64; 3],
    /// `platform.lead`: slider travel per end-effector turn `h` [m/rev] (screw lead, or
    /// `2 pi` times the pinion's pitch radius), non-zero; its sign sets the sense of `phi`.
    pub lead: f64,
    /// `platform.offset`: slider travel at `phi = 0` [m] (the seed's `z0`).
    pub offset: f64,
    /// `platform.phi_min`: lower limit of `phi` [rad].
    pub phi_min: f64,
    /// `platform.phi_max`: upper limit of `phi` [rad].
    pub phi_max: f64,
}

/// The platform transmission of a [`Model`](crate::Model), precomputed from the parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Platform {
    /// Kind of transmission.
    pub kind: PlatformKind,
    /// Unit axis of the slider's travel in the base frame.
    pub axis: Vector3<f64>,
    /// `h / 2 pi`: slider travel per radian of `phi` [m/rad].
    pub lead: f64,
    /// Slider travel at `phi = 0` [m].
    pub offset: f64,
    /// Lower limit of `phi` (travel of the transmission) [rad].
    pub phi_min: f64,
    /// Upper limit of `phi` [rad].
    pub phi_max: f64,
    /// Platform-joint offset `r (cos g_i, sin g_i, 0)` of each limb [m].
    pub attach: [Vector3<f64>; N_LIMBS],
    /// `s_i`: 1 for a limb on the slider, 0 for a limb on the carrier.
    pub slider: [f64; N_LIMBS],
}

impl Platform {
    /// How the translating transmission gears `phi` to the slider's travel: `"screw pair"` for
    /// a vertical axis (the Heli4-type platform), `"rack and pinion"` for any other axis (the
    /// I4L-type platform).
    pub fn gearing(&self) -> &'static str {
        if self.is_screw() {
            "screw pair"
        } else {
            "rack and pinion"
        }
    }

    /// The architecture this transmission is the platform of: `"Heli4-type"` (screw pair) or
    /// `"I4L-type"` (rack and pinion).
    pub fn architecture(&self) -> &'static str {
        if self.is_screw() {
            "Heli4-type"
        } else {
            "I4L-type"
        }
    }

    /// The axis is vertical (to 1e-12): a screw pair.
    fn is_screw(&self) -> bool {
        self.axis.z.abs() > 1.0 - 1e-12
    }

    /// The transmission of `pp` with the platform joints at radius `r` [m], angle `g_i`
    /// [rad] about the platform centre, on the sub-platform `on[i]` (the axis is normalised;
    /// validation rejects one that is not a unit vector).
    pub fn new(
        pp: &PlatformParams,
        r: f64,
        attach_angle: [f64; N_LIMBS],
        on: [SubPlatform; N_LIMBS],
    ) -> Platform {
        let axis = Vector3::from(pp.axis);
        let norm = axis.norm();
        Platform {
            kind: pp.kind,
            axis: if norm > 0.0 { axis / norm } else { axis },
            lead: pp.lead / std::f64::consts::TAU,
            offset: pp.offset,
            phi_min: pp.phi_min,
            phi_max: pp.phi_max,
            attach: attach_angle.map(|g| {
                let (s, c) = g.sin_cos();
                Vector3::new(r * c, r * s, 0.0)
            }),
            slider: on.map(|p| if p == SubPlatform::Slider { 1.0 } else { 0.0 }),
        }
    }

    /// Slider travel relative to the carrier, `offset + lead phi` [m].
    #[inline]
    pub fn travel(&self, phi: f64) -> f64 {
        self.offset + self.lead * phi
    }

    /// The rotation `phi = (w - offset) / lead` [rad] of a slider travel `w` [m]: the inverse
    /// of [`Platform::travel`].
    #[inline]
    pub fn phi_of_travel(&self, w: f64) -> f64 {
        (w - self.offset) / self.lead
    }

    /// Rate of the slider's travel relative to the carrier, `lead phi_dot` [m/s].
    #[inline]
    pub fn travel_rate(&self, phi_dot: f64) -> f64 {
        self.lead * phi_dot
    }

    /// Centre of the slider at `pose`: `p + (offset + lead phi) axis` [m].
    #[inline]
    pub fn slider_centre(&self, pose: &Vector4<f64>) -> Vector3<f64> {
        Vector3::new(pose[0], pose[1], pose[2]) + self.travel(pose[3]) * self.axis
    }

    /// Platform joint `C_i(pose)` [m] (Eq. 1c, generalised to any axis).
    #[inline]
    pub fn joint(&self, i: usize, pose: &Vector4<f64>) -> Vector3<f64> {
        let w = self.slider[i] * self.travel(pose[3]);
        let a = &self.attach[i];
        Vector3::new(
            pose[0] + a.x + w * self.axis.x,
            pose[1] + a.y + w * self.axis.y,
            pose[2] + a.z + w * self.axis.z,
        )
    }

    /// `Cdot_i` for a platform velocity `pose_dot` [m/s].
    #[inline]
    pub fn joint_velocity(&self, i: usize, pose_dot: &Vector4<f64>) -> Vector3<f64> {
        let k = self.slider[i] * self.travel_rate(pose_dot[3]);
        Vector3::new(
            pose_dot[0] + k * self.axis.x,
            pose_dot[1] + k * self.axis.y,
            pose_dot[2] + k * self.axis.z,
        )
    }

    /// Row `i` of `J_x` (Eq. 6a, 7a) for the distal link `n_i = C_i - B_i`:
    /// `(n_i^T, s_i lead n_i . axis)`, i.e. `n_i^T dC_i/dpose`.
    #[inline]
    pub fn jx_row(&self, i: usize, n: &Vector3<f64>) -> [f64; 4] {
        [
            n.x,
            n.y,
            n.z,
            self.slider[i] * self.lead * n.dot(&self.axis),
        ]
    }

    /// `dC_i/dpose` (3x4): `[I_3 | s_i lead axis]`; the carrier's `[I_3 | 0]` for `s_i = 0`.
    #[inline]
    pub fn joint_jacobian(&self, i: usize) -> Matrix3x4<f64> {
        self.sub_platform_jacobian(self.slider[i])
    }

    /// Velocity map of the slider's centre (`H_u` of Eq. 9a, generalised): `[I_3 | lead axis]`.
    #[inline]
    pub fn slider_jacobian(&self) -> Matrix3x4<f64> {
        self.sub_platform_jacobian(1.0)
    }

    /// Velocity map of the carrier's centre (`H_l` of Eq. 9b): `[I_3 | 0]`.
    #[inline]
    pub fn carrier_jacobian(&self) -> Matrix3x4<f64> {
        self.sub_platform_jacobian(0.0)
    }

    #[inline]
    fn sub_platform_jacobian(&self, s: f64) -> Matrix3x4<f64> {
        let k = s * self.lead;
        Matrix3x4::new(
            1.0,
            0.0,
            0.0,
            k * self.axis.x,
            0.0,
            1.0,
            0.0,
            k * self.axis.y,
            0.0,
            0.0,
            1.0,
            k * self.axis.z,
        )
    }

    /// `phi` within `[phi_min, phi_max]` (false for NaN).
    #[inline]
    pub fn phi_within_limits(&self, phi: f64) -> bool {
        phi >= self.phi_min && phi <= self.phi_max
    }

    /// Number of limbs on the slider.
    pub fn n_slider(&self) -> usize {
        self.slider.iter().filter(|&&s| s > 0.0).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;

    #[test]
    fn phi_of_travel_inverts_travel_on_both_robots() {
        for p in [RobotParams::prototype(), RobotParams::i4l()] {
            let on = p.limbs.map(|l| l.platform);
            let pf = Platform::new(&p.platform, p.geometry.r, [0.0; N_LIMBS], on);
            for phi in [-2.5, -0.3, 0.0, 1.0, 3.0] {
                let w = pf.travel(phi);
                assert!((pf.phi_of_travel(w) - phi).abs() < 1e-12, "{phi}");
            }
        }
    }
}
