//! Building a [`Model`]: the frames precomputed from the parameters and the home pose found
//! by the one usability check. This module sits above [`crate::kinematics`] (which defines the
//! `Model` type and its geometry), [`crate::jacobian`] and [`crate::config`] (whose
//! [`Model::usable`] the home search calls), so the core's modules form a DAG: nothing below
//! calls back into construction.

use nalgebra::{Matrix3, Vector3, Vector4};

use crate::config::UsableOptions;
use crate::error::{Error, Result};
use crate::kinematics::{LimbFrame, Model};
use crate::params::RobotParams;
use crate::platform::Platform;

/// `Rz(pan) Ry(tilt)`.
fn arm_frame(pan: f64, tilt: f64) -> Matrix3<f64> {
    let (sp, cp) = pan.sin_cos();
    let (st, ct) = tilt.sin_cos();
    let rz = Matrix3::new(cp, -sp, 0.0, sp, cp, 0.0, 0.0, 0.0, 1.0);
    let ry = Matrix3::new(ct, 0.0, st, 0.0, 1.0, 0.0, -st, 0.0, ct);
    rz * ry
}

impl Model {
    /// Validate the parameters, precompute the frames and check that the robot assembles
    /// (some pose below the base centre is reachable in the working mode).
    pub fn new(params: RobotParams) -> Result<Model> {
        params.validate()?;
        let limbs = core::array::from_fn(|i| {
            let lp = &params.limbs[i];
            let rot = arm_frame(lp.pan, lp.tilt);
            LimbFrame {
                a: Vector3::from(lp.base),
                rot,
                rot_t: rot.transpose(),
                u: rot.column(2).into_owned(),
            }
        });
        let platform = Platform::new(
            &params.platform,
            params.geometry.r,
            params.limbs.map(|l| l.attach_angle),
            params.limbs.map(|l| l.platform),
        );
        let mut model = Model {
            params,
            limbs,
            platform,
            home: Vector4::zeros(),
        };
        model.home = model.find_home()?;
        Ok(model)
    }

    /// The same robot carrying `payload` [kg] instead of `inertia.payload` (only the masses
    /// change: kinematics, transmission and home are this model's). `Error::Parameter` with
    /// `key` for a payload outside the range of `inertia.payload`
    /// ([`RobotParams::with_payload`]). Build a mass model of it for a payload override.
    pub fn with_payload(&self, payload: f64, key: &'static str) -> Result<Model> {
        Ok(Model {
            params: self.params.with_payload(payload, key)?,
            ..*self
        })
    }

    /// Scan the vertical axis below the base centre (`x = y = phi = 0`) for the longest
    /// interval that is [`Model::usable`] in the working mode with both singularity measures
    /// at least ten times their thresholds (joint limits not applied), and return its midpoint.
    pub(crate) fn find_home(&self) -> Result<Vector4<f64>> {
        let g = &self.params.geometry;
        let opts = UsableOptions {
            joint_limits: false,
            ..UsableOptions::of(self).scaled(10.0)
        };
        let top = self
            .limbs
            .iter()
            .map(|lf| lf.a.z)
            .fold(f64::NEG_INFINITY, f64::max);
        let reach = g.b + g.l + self.platform.offset.abs();
        let n = 400;
        // The longest run of good samples; the failures counted per verdict code.
        let (mut best, mut run_start) = ((0usize, 0usize), None::<usize>);
        let mut failures = [0usize; 10];
        for k in 1..=n {
            let good = k < n && {
                let pose = Vector4::new(0.0, 0.0, top - reach * k as f64 / n as f64, 0.0);
                match self.usable(&pose, self.params.mode, &opts) {
                    Ok(_) => true,
                    Err(v) => {
                        failures[v.code() as usize] += 1;
                        false
                    }
                }
            };
            match (good, run_start) {
                (true, None) => run_start = Some(k),
                (false, Some(s)) => {
                    if k - s > best.1 - best.0 {
                        best = (s, k);
                    }
                    run_start = None;
                }
                _ => {}
            }
        }
        if best.1 - best.0 < 2 {
            // Name what failed most along the axis.
            let worst = (1..failures.len())
                .max_by_key(|&c| failures[c])
                .unwrap_or(0);
            let (key, reason) = match worst {
                3 => (
                    "limb.platform",
                    "the robot cannot assemble: every reachable pose below the base centre is \
                     a parallel (type II) singularity in the working mode. With a horizontal \
                     platform.axis, the split of limb.platform decides: the slider's limbs must \
                     face the carrier's across the axis (e.g. 1-2 against 3-4, see \
                     docs/kinematics.md)",
                ),
                4 => (
                    "geometry.working_mode",
                    "the robot cannot assemble: every reachable pose below the base centre is \
                     a serial (type I) singularity in the working mode (check the working mode, \
                     limb.tilt and limb.pan)",
                ),
                8 => (
                    "limits.arm_clearance",
                    "the robot cannot assemble: the proximal arms are closer than \
                     limits.arm_clearance at every reachable pose below the base centre",
                ),
                _ => (
                    "geometry",
                    "the robot cannot assemble: no pose below the base centre is reachable \
                     and usable (non-singular, arms clear) in the working mode (check b, l, \
                     r, the limb bases and limits.arm_clearance)",
                ),
            };
            return Err(Error::Parameter {
                key,
                limb: None,
                value: failures[worst] as f64,
                reason,
            });
        }
        let k_mid = (best.0 + best.1 - 1) as f64 / 2.0;
        Ok(Vector4::new(0.0, 0.0, top - reach * k_mid / n as f64, 0.0))
    }
}
