//! Closed-loop sampled-data simulation (DESIGN §3; `docs/simulation.md`).
//!
//! The plant state is kept in **task space**, `x = (pose, pose_dot)`: the joint state follows in
//! closed form (`theta = IK(pose)`, `theta_dot = J_theta^-1 J_x pose_dot`), the plant's forward
//! dynamics give `theta_ddot`, and `pose_ddot = J theta_ddot + J_x^-1 beta`. No iterative forward
//! geometry runs in the integrator.
//!
//! The controller runs at the control period `T` with a zero-order hold (sampled mode), or at
//! every integrator stage (continuous-time mode). The plant is integrated by classical RK4 with
//! `substeps` fixed steps per period, so the torque discontinuities of the hold fall on step
//! boundaries and every step integrates a smooth right-hand side.
//!
//! The reference is a Cartesian trajectory sampled on a uniform grid, interpolated between the
//! nodes by quintic Hermite polynomials (exact position, velocity and acceleration at the nodes,
//! C2), then mapped to joints by [`Model::joint_reference`] (exact Jacobians and bias).
//!
//! Everything is deterministic (the torque noise comes from an in-crate seeded PRNG) and the
//! loop does not allocate: the caller passes the log buffers ([`SimLog`]).

use nalgebra::Vector4;

use crate::control::{Controller, JointState, Reference};
use crate::dynamics::{solve_mass, Friction, MassModel};
use crate::error::{check_finite, Error, Result};
use crate::jacobian::Jacobians;
use crate::kinematics::{LoopGeometry, Model};
use crate::params::N_LIMBS;

// --------------------------------------------------------------------------------------------
// Reference
// --------------------------------------------------------------------------------------------

/// A Cartesian reference on a uniform time grid `t_k = t0 + k dt`, `k = 0..n`, borrowed from the
/// caller: `pose`, `pose_dot`, `pose_ddot` are row-major `(n, 4)` slices (length `4 n`).
#[derive(Clone, Copy, Debug)]
pub struct CartesianReference<'a> {
    t0: f64,
    dt: f64,
    n: usize,
    pose: &'a [f64],
    pose_dot: &'a [f64],
    pose_ddot: &'a [f64],
}

#[inline]
fn row(a: &[f64], k: usize) -> Vector4<f64> {
    Vector4::new(a[4 * k], a[4 * k + 1], a[4 * k + 2], a[4 * k + 3])
}

impl<'a> CartesianReference<'a> {
    /// Check and wrap the grid: `dt > 0` finite (key `dt_ref`), `t0` finite, at least two
    /// samples, the three arrays of equal length `4 n` and finite.
    pub fn new(
        t0: f64,
        dt: f64,
        pose: &'a [f64],
        pose_dot: &'a [f64],
        pose_ddot: &'a [f64],
    ) -> Result<Self> {
        if !(dt > 0.0) || !dt.is_finite() {
            return Err(param(
                "dt_ref",
                dt,
                "the reference step must be finite and > 0",
            ));
        }
        if !t0.is_finite() {
            return Err(param("t0", t0, "the start time must be finite"));
        }
        if pose.len() % N_LIMBS != 0 || pose.len() < 2 * N_LIMBS {
            return Err(Error::Shape {
                what: "reference pose (at least 2 rows of 4)",
                expected: 2 * N_LIMBS,
                got: pose.len(),
            });
        }
        for (what, a) in [
            ("reference pose_dot", pose_dot),
            ("reference pose_ddot", pose_ddot),
        ] {
            if a.len() != pose.len() {
                return Err(Error::Shape {
                    what,
                    expected: pose.len(),
                    got: a.len(),
                });
            }
        }
        let n = pose.len() / N_LIMBS;
        for (what, a) in [
            ("reference pose", pose),
            ("reference pose_dot", pose_dot),
            ("reference pose_ddot", pose_ddot),
        ] {
            for k in 0..n {
                crate::error::check_finite_at(what, &a[4 * k..4 * k + 4], k)?;
            }
        }
        Ok(CartesianReference {
            t0,
            dt,
            n,
            pose,
            pose_dot,
            pose_ddot,
        })
    }

    /// Number of grid nodes.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false (a reference has at least two nodes).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// First time [s].
    pub fn t0(&self) -> f64 {
        self.t0
    }

    /// Last time `t0 + (n - 1) dt` [s].
    pub fn t_end(&self) -> f64 {
        self.t0 + (self.n - 1) as f64 * self.dt
    }

    /// `(pose, pose_dot, pose_ddot)` at `t` by quintic Hermite interpolation of the two
    /// neighbouring nodes (exact at the nodes; times outside the grid are clamped to it).
    #[inline]
    pub fn sample(&self, t: f64) -> [Vector4<f64>; 3] {
        let u = ((t - self.t0) / self.dt).max(0.0);
        let k = (u.floor() as usize).min(self.n - 2);
        let s = (u - k as f64).min(1.0);
        if s == 0.0 {
            return [
                row(self.pose, k),
                row(self.pose_dot, k),
                row(self.pose_ddot, k),
            ];
        }
        let h = self.dt;
        let (p0, v0, a0) = (
            row(self.pose, k),
            row(self.pose_dot, k),
            row(self.pose_ddot, k),
        );
        let (p1, v1, a1) = (
            row(self.pose, k + 1),
            row(self.pose_dot, k + 1),
            row(self.pose_ddot, k + 1),
        );
        let (s2, s3) = (s * s, s * s * s);
        let (s4, s5) = (s3 * s, s3 * s2);
        // Quintic Hermite basis and its first two derivatives in s.
        let h0 = [
            1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5,
            -30.0 * s2 + 60.0 * s3 - 30.0 * s4,
            -60.0 * s + 180.0 * s2 - 120.0 * s3,
        ];
        let h1 = [
            s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5,
            1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4,
            -36.0 * s + 96.0 * s2 - 60.0 * s3,
        ];
        let h2 = [
            0.5 * (s2 - 3.0 * s3 + 3.0 * s4 - s5),
            0.5 * (2.0 * s - 9.0 * s2 + 12.0 * s3 - 5.0 * s4),
            0.5 * (2.0 - 18.0 * s + 36.0 * s2 - 20.0 * s3),
        ];
        let h4 = [
            -4.0 * s3 + 7.0 * s4 - 3.0 * s5,
            -12.0 * s2 + 28.0 * s3 - 15.0 * s4,
            -24.0 * s + 84.0 * s2 - 60.0 * s3,
        ];
        let h5 = [
            0.5 * (s3 - 2.0 * s4 + s5),
            0.5 * (3.0 * s2 - 8.0 * s3 + 5.0 * s4),
            0.5 * (6.0 * s - 24.0 * s2 + 20.0 * s3),
        ];
        let dp = p1 - p0;
        let scale = [1.0, 1.0 / h, 1.0 / (h * h)];
        let out: [Vector4<f64>; 3] = core::array::from_fn(|d| {
            let v = p0 * if d == 0 { 1.0 } else { 0.0 }
                + dp * (-h0[d] + if d == 0 { 1.0 } else { 0.0 })
                + v0 * (h * h1[d])
                + a0 * (h * h * h2[d])
                + v1 * (h * h4[d])
                + a1 * (h * h * h5[d]);
            v * scale[d]
        });
        out
    }

    /// The full reference at `t`: Cartesian by [`CartesianReference::sample`], joint by
    /// [`Model::joint_reference`] in the model's working mode.
    #[inline]
    pub fn at(&self, model: &Model, t: f64) -> Result<Reference> {
        let [pose, pose_dot, pose_ddot] = self.sample(t);
        let [theta, theta_dot, theta_ddot] =
            model.joint_reference(&pose, &pose_dot, &pose_ddot, model.params.mode)?;
        Ok(Reference {
            pose,
            pose_dot,
            theta,
            theta_dot,
            theta_ddot,
        })
    }
}

// --------------------------------------------------------------------------------------------
// Configuration
// --------------------------------------------------------------------------------------------

/// The simulated machine: its mass model and friction (chosen apart from the controller's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant {
    /// Mass model of the plant (default: [`MassModel::rigid`]).
    pub mass: MassModel,
    /// Friction of the plant (default: viscous + Coulomb of the parameters, no `lambda` term).
    pub friction: Friction,
}

impl Plant {
    /// The default plant: rigid model (slender distal rods) + the parameters' friction.
    pub fn rigid(model: &Model) -> Plant {
        Plant {
            mass: MassModel::rigid(&model.params, Default::default()),
            friction: Friction::from_params(&model.params.friction, 0.0),
        }
    }
}

/// How the controller obtains `theta_dot`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum VelocityEstimator {
    /// The true rate (of the quantised position's exact derivative: the plant's `theta_dot`).
    #[default]
    Exact,
    /// Backward difference of the measured positions, `(theta_k - theta_(k-1)) / T`.
    Difference,
    /// The backward difference through a first-order low-pass of cutoff `cutoff` [Hz]:
    /// `w_k = a w_(k-1) + (1 - a) d_k`, `a = exp(-2 pi cutoff T)`.
    Filtered {
        /// Cutoff frequency [Hz] (> 0).
        cutoff: f64,
    },
}

/// Options of one simulation run. Build with [`SimConfig::new`] and change fields, then
/// [`simulate`] checks them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimConfig {
    /// Control (sampled mode) and logging period `T` [s] (> 0).
    pub period: f64,
    /// RK4 steps per period (>= 1).
    pub substeps: usize,
    /// Number of periods; the log has `steps + 1` samples, `t_k = t0 + k T`.
    pub steps: usize,
    /// Evaluate the controller at every RK4 stage instead of holding it over the period.
    pub continuous: bool,
    /// Encoder resolution [counts/rev]: measured angles are rounded to `2 pi / counts`.
    pub encoder_counts: Option<u64>,
    /// Velocity estimation (only [`VelocityEstimator::Exact`] in continuous mode).
    pub velocity: VelocityEstimator,
    /// One-sample computation delay: the torque computed at `t_k` is applied over
    /// `[t_(k+1), t_(k+2))` (sampled mode only). The first period applies the first command.
    pub delay: bool,
    /// Standard deviation of white Gaussian torque noise added to every joint's command,
    /// held over each period [N m] (>= 0).
    pub torque_noise: f64,
    /// Seed of the noise generator.
    pub seed: u64,
    /// Divergence limit on `max_i |e_i|` [rad] (> 0).
    pub max_error: f64,
    /// Offset of the initial pose from the reference's (x, y, z, phi) [m, m, m, rad]; the
    /// initial velocity is the reference's.
    pub initial_offset: Vector4<f64>,
}

impl SimConfig {
    /// Sampled mode at period `period` for `steps` periods, one RK4 step per period, exact
    /// measurements, no delay or noise, divergence at `|e| > 0.5 rad`.
    pub fn new(period: f64, steps: usize) -> SimConfig {
        SimConfig {
            period,
            substeps: 1,
            steps,
            continuous: false,
            encoder_counts: None,
            velocity: VelocityEstimator::Exact,
            delay: false,
            torque_noise: 0.0,
            seed: 0,
            max_error: 0.5,
            initial_offset: Vector4::zeros(),
        }
    }

    /// Check every option against the reference; `Error::Parameter` names it.
    pub fn validate(&self, reference: &CartesianReference<'_>) -> Result<()> {
        if !(self.period > 0.0) || !self.period.is_finite() {
            return Err(param("period", self.period, "must be finite and > 0"));
        }
        if self.substeps == 0 {
            return Err(param("substeps", 0.0, "must be >= 1"));
        }
        if self.steps == 0 {
            return Err(param("steps", 0.0, "must be >= 1"));
        }
        let end = reference.t0 + self.steps as f64 * self.period;
        if end > reference.t_end() + 1e-9 * self.period.max(1.0) {
            return Err(param(
                "steps",
                self.steps as f64,
                "steps * period runs past the end of the reference",
            ));
        }
        if let Some(c) = self.encoder_counts {
            if c < 4 {
                return Err(param("encoder_counts", c as f64, "must be >= 4 counts/rev"));
            }
        }
        if let VelocityEstimator::Filtered { cutoff } = self.velocity {
            if !(cutoff > 0.0) || !cutoff.is_finite() {
                return Err(param(
                    "velocity_cutoff",
                    cutoff,
                    "must be finite and > 0 Hz",
                ));
            }
        }
        if self.continuous && self.velocity != VelocityEstimator::Exact {
            return Err(param(
                "velocity_estimator",
                f64::NAN,
                "a difference estimator needs a sampled controller (a control rate)",
            ));
        }
        if self.continuous && self.delay {
            return Err(param(
                "delay",
                1.0,
                "a computation delay needs a sampled controller (a control rate)",
            ));
        }
        if !(self.torque_noise >= 0.0) || !self.torque_noise.is_finite() {
            return Err(param(
                "torque_noise",
                self.torque_noise,
                "must be finite and >= 0",
            ));
        }
        if !(self.max_error > 0.0) {
            return Err(param("max_error", self.max_error, "must be > 0"));
        }
        check_finite("initial_offset", self.initial_offset.as_slice())?;
        Ok(())
    }
}

fn param(key: &'static str, value: f64, reason: &'static str) -> Error {
    Error::Parameter {
        key,
        limb: None,
        value,
        reason,
    }
}

// --------------------------------------------------------------------------------------------
// Log and summary
// --------------------------------------------------------------------------------------------

/// Caller-provided log buffers, one row per sample `k = 0..=steps`. `t` has `steps + 1`
/// values; every other buffer is row-major `(steps + 1, 4)`.
#[derive(Debug)]
pub struct SimLog<'a> {
    /// Time [s].
    pub t: &'a mut [f64],
    /// Plant joint angles [rad].
    pub theta: &'a mut [f64],
    /// Plant joint rates [rad/s].
    pub theta_dot: &'a mut [f64],
    /// Reference `theta_d` [rad].
    pub theta_d: &'a mut [f64],
    /// Reference `theta_dot_d` [rad/s].
    pub theta_dot_d: &'a mut [f64],
    /// Reference `theta_ddot_d` [rad/s^2].
    pub theta_ddot_d: &'a mut [f64],
    /// Applied torque (after noise and saturation) over `[t_k, t_(k+1))`; in continuous mode
    /// the torque at `t_k` [N m].
    pub tau: &'a mut [f64],
    /// Plant pose [m, m, m, rad].
    pub pose: &'a mut [f64],
    /// Plant pose rate [m/s, rad/s].
    pub pose_dot: &'a mut [f64],
    /// Reference pose [m, m, m, rad].
    pub pose_d: &'a mut [f64],
}

impl SimLog<'_> {
    fn check(&self, samples: usize) -> Result<()> {
        if self.t.len() != samples {
            return Err(Error::Shape {
                what: "log buffer t",
                expected: samples,
                got: self.t.len(),
            });
        }
        for (what, b) in [
            ("log buffer theta", &self.theta),
            ("log buffer theta_dot", &self.theta_dot),
            ("log buffer theta_d", &self.theta_d),
            ("log buffer theta_dot_d", &self.theta_dot_d),
            ("log buffer theta_ddot_d", &self.theta_ddot_d),
            ("log buffer tau", &self.tau),
            ("log buffer pose", &self.pose),
            ("log buffer pose_dot", &self.pose_dot),
            ("log buffer pose_d", &self.pose_d),
        ] {
            if b.len() != 4 * samples {
                return Err(Error::Shape {
                    what,
                    expected: 4 * samples,
                    got: b.len(),
                });
            }
        }
        Ok(())
    }
}

#[inline]
fn put(buf: &mut [f64], k: usize, v: &Vector4<f64>) {
    buf[4 * k..4 * k + 4].copy_from_slice(v.as_slice());
}

/// What a finished run reports besides the log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimSummary {
    /// Periods simulated.
    pub steps: usize,
    /// Logged samples (`steps + 1`).
    pub samples: usize,
    /// Per joint: the number of logged samples at which its command was clipped.
    pub saturation: [u64; N_LIMBS],
    /// Evaluations of the plant's right-hand side.
    pub rhs_evaluations: usize,
}

// --------------------------------------------------------------------------------------------
// Noise
// --------------------------------------------------------------------------------------------

/// Deterministic Gaussian generator: SplitMix64 (Steele, Lea, Flood 2014) + Box-Muller.
#[derive(Clone, Copy, Debug)]
pub struct Gaussian {
    state: u64,
    spare: Option<f64>,
}

impl Gaussian {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Gaussian {
        Gaussian {
            state: seed,
            spare: None,
        }
    }

    /// Next 64 random bits (SplitMix64).
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `(0, 1)`.
    #[inline]
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal sample.
    #[inline]
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * self.uniform()).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

// --------------------------------------------------------------------------------------------
// Plant
// --------------------------------------------------------------------------------------------

/// The plant's joint-side quantities at a task-space state.
struct PlantPoint {
    theta: Vector4<f64>,
    theta_dot: Vector4<f64>,
    geo: LoopGeometry,
    jac: Jacobians,
}

/// Map a plant-side error to `Diverged` at `time` / `step`.
fn diverged(e: Error, time: f64, step: usize) -> Error {
    let (reason, value) = match e {
        Error::Unreachable { discriminant, .. } => (
            "the plant pose is unreachable (a limb's loop cannot close)",
            discriminant,
        ),
        Error::Singular { measure, .. } => ("the plant reached a singularity", measure),
        Error::NotPositiveDefinite { .. } => {
            ("the plant mass matrix is not positive definite", f64::NAN)
        }
        Error::NonFinite { value, .. } => ("the plant state is not finite", value),
        Error::NoConvergence { residual, .. } => (
            "forward geometry of the measured angles did not converge",
            residual,
        ),
        Error::WrongMode { .. } => ("the measured angles left the working mode", f64::NAN),
        other => return other,
    };
    Error::Diverged {
        time,
        step,
        value,
        reason,
    }
}

#[inline]
fn plant_point(model: &Model, pose: &Vector4<f64>, pose_dot: &Vector4<f64>) -> Result<PlantPoint> {
    check_finite("plant state", pose.as_slice())?;
    check_finite("plant state", pose_dot.as_slice())?;
    let theta = model.inverse_kinematics(pose, model.params.mode)?;
    let geo = model.loop_geometry(pose, &theta);
    let jac = model.jacobians_of(&geo, pose)?;
    let theta_dot = (jac.jx * pose_dot).component_div(&jac.jtheta);
    Ok(PlantPoint {
        theta,
        theta_dot,
        geo,
        jac,
    })
}

/// `pose_ddot = J theta_ddot + J_x^-1 beta` with `theta_ddot` from the plant's forward dynamics.
#[inline]
fn plant_accel(
    model: &Model,
    plant: &Plant,
    pose: &Vector4<f64>,
    p: &PlantPoint,
    tau: &Vector4<f64>,
) -> Result<Vector4<f64>> {
    let d = model.assemble(&plant.mass, &p.geo, &p.jac, &p.theta_dot);
    let rhs = tau - d.c - d.g - plant.friction.torque(&p.theta, &p.theta_dot);
    let theta_ddot = solve_mass(&d.m, &rhs, pose)?;
    let beta = model.bias(&p.geo, &p.theta_dot, &d.pose_dot);
    Ok(p.jac.j * theta_ddot + p.jac.jx_inv * beta)
}

// --------------------------------------------------------------------------------------------
// The loop
// --------------------------------------------------------------------------------------------

/// Measurement and estimation state of the sampled controller.
struct Sensor {
    quantum: Option<f64>,
    velocity: VelocityEstimator,
    prev_theta: Vector4<f64>,
    filtered: Vector4<f64>,
    alpha: f64,
}

impl Sensor {
    #[inline]
    fn quantise(&self, theta: &Vector4<f64>) -> Vector4<f64> {
        match self.quantum {
            None => *theta,
            Some(q) => theta.map(|a| (a / q).round() * q),
        }
    }

    /// Measured angles and estimated rates at sample `k`.
    #[inline]
    fn measure(
        &mut self,
        k: usize,
        period: f64,
        theta: &Vector4<f64>,
        theta_dot: &Vector4<f64>,
    ) -> (Vector4<f64>, Vector4<f64>) {
        let th = self.quantise(theta);
        let w = match self.velocity {
            VelocityEstimator::Exact => *theta_dot,
            VelocityEstimator::Difference | VelocityEstimator::Filtered { .. } => {
                // At k = 0 the estimator starts from the true rate (the machine at rest or
                // on a known trajectory before the run).
                let d = if k == 0 {
                    *theta_dot
                } else {
                    Vector4::from_fn(|i, _| {
                        crate::control::wrap_angle(th[i] - self.prev_theta[i]) / period
                    })
                };
                if let VelocityEstimator::Filtered { .. } = self.velocity {
                    if k == 0 {
                        self.filtered = d;
                    } else {
                        self.filtered = self.alpha * self.filtered + (1.0 - self.alpha) * d;
                    }
                    self.filtered
                } else {
                    d
                }
            }
        };
        self.prev_theta = th;
        (th, w)
    }
}

struct Loop<'m> {
    model: &'m Model,
    plant: &'m Plant,
    ctrl: &'m Controller,
    reference: &'m CartesianReference<'m>,
    quantum: Option<f64>,
    rhs: usize,
}

impl Loop<'_> {
    /// The controller's command at a plant point: measured state (quantised angles, with the
    /// pose by forward geometry warm-started at the true pose) and the reference.
    #[inline]
    fn command(
        &self,
        pose: &Vector4<f64>,
        p: &PlantPoint,
        theta_m: &Vector4<f64>,
        theta_dot_m: &Vector4<f64>,
        r: &Reference,
    ) -> Result<Vector4<f64>> {
        if self.quantum.is_none() {
            let state = JointState {
                pose: *pose,
                theta: *theta_m,
                theta_dot: *theta_dot_m,
            };
            return self
                .ctrl
                .command_with(self.model, &p.geo, &p.jac, &state, r);
        }
        let pose_m = if self.ctrl.law.needs_state_model() {
            self.model
                .forward_kinematics(theta_m, Some(pose), self.model.params.mode)?
        } else {
            *pose
        };
        let state = JointState {
            pose: pose_m,
            theta: *theta_m,
            theta_dot: *theta_dot_m,
        };
        self.ctrl.command(self.model, &state, r)
    }

    /// Derivative of the task-space state at `(pose, pose_dot)` under torque `tau`.
    #[inline]
    fn deriv(
        &mut self,
        pose: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
        tau: &Vector4<f64>,
    ) -> Result<Vector4<f64>> {
        self.rhs += 1;
        let p = plant_point(self.model, pose, pose_dot)?;
        plant_accel(self.model, self.plant, pose, &p, tau)
    }

    /// Derivative in continuous-time mode: the controller at the stage time `t`. Errors of
    /// the reference are kept apart from the plant's ([`StageError`]).
    #[inline]
    fn deriv_continuous(
        &mut self,
        t: f64,
        pose: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
        noise: &Vector4<f64>,
    ) -> std::result::Result<Vector4<f64>, StageError> {
        self.rhs += 1;
        let p = plant_point(self.model, pose, pose_dot).map_err(StageError::Plant)?;
        let r = self
            .reference
            .at(self.model, t)
            .map_err(StageError::Reference)?;
        let theta_m = match self.quantum {
            None => p.theta,
            Some(q) => p.theta.map(|a| (a / q).round() * q),
        };
        let cmd = self
            .command(pose, &p, &theta_m, &p.theta_dot, &r)
            .map_err(StageError::Plant)?;
        let mut dummy = [0u64; N_LIMBS];
        let tau = self.ctrl.saturate(&(cmd + noise), &mut dummy);
        plant_accel(self.model, self.plant, pose, &p, &tau).map_err(StageError::Plant)
    }
}

/// An error at an RK4 stage in continuous time: of the plant (-> `Diverged` with the time)
/// or of the reference (returned as it is, with the step as its sample).
enum StageError {
    Plant(Error),
    Reference(Error),
}

/// Run one closed-loop simulation from `t0` of the reference for `config.steps` periods,
/// filling `log` (see [`SimLog`]).
///
/// The plant starts on the reference (`pose_d(t0) + initial_offset`, `pose_dot_d(t0)`).
/// Divergence - a non-finite state, `max_i |e_i| > config.max_error`, an unreachable or
/// singular plant pose, a mass matrix that is not positive definite - returns
/// [`Error::Diverged`] with the time and step; the log is filled up to the last good sample.
/// An error in the reference itself (e.g. unreachable) is returned with the step as sample.
pub fn simulate(
    model: &Model,
    plant: &Plant,
    controller: &Controller,
    reference: &CartesianReference<'_>,
    config: &SimConfig,
    log: &mut SimLog<'_>,
) -> Result<SimSummary> {
    config.validate(reference)?;
    let samples = config.steps + 1;
    log.check(samples)?;
    let period = config.period;
    let quantum = config
        .encoder_counts
        .map(|c| std::f64::consts::TAU / c as f64);
    let alpha = match config.velocity {
        VelocityEstimator::Filtered { cutoff } => (-std::f64::consts::TAU * cutoff * period).exp(),
        _ => 0.0,
    };
    let mut sensor = Sensor {
        quantum,
        velocity: config.velocity,
        prev_theta: Vector4::zeros(),
        filtered: Vector4::zeros(),
        alpha,
    };
    let mut lp = Loop {
        model,
        plant,
        ctrl: controller,
        reference,
        quantum,
        rhs: 0,
    };
    let mut rng = Gaussian::new(config.seed);
    let mut saturation = [0u64; N_LIMBS];

    let r0 = reference
        .at(model, reference.t0)
        .map_err(|e| e.at_sample(0))?;
    let mut pose = r0.pose + config.initial_offset;
    let mut pose_dot = r0.pose_dot;
    let mut pending: Option<Vector4<f64>> = None;
    let h = period / config.substeps as f64;

    for k in 0..samples {
        let t = reference.t0 + k as f64 * period;
        let p = plant_point(model, &pose, &pose_dot).map_err(|e| diverged(e, t, k))?;
        let r = reference.at(model, t).map_err(|e| e.at_sample(k))?;
        let mut emax = 0.0f64;
        for i in 0..N_LIMBS {
            let e = crate::control::wrap_angle(p.theta[i] - r.theta[i]).abs();
            // NaN sticks: once a limb's error is NaN, no later finite one replaces it.
            if !(e <= emax) || emax.is_nan() {
                emax = if emax.is_nan() { emax } else { e };
            }
        }
        if !(emax <= config.max_error) {
            return Err(Error::Diverged {
                time: t,
                step: k,
                value: emax,
                reason: "the joint error max_i |theta_i - theta_d,i| [rad] exceeded max_error",
            });
        }
        let (theta_m, theta_dot_m) = sensor.measure(k, period, &p.theta, &p.theta_dot);
        let cmd = lp
            .command(&pose, &p, &theta_m, &theta_dot_m, &r)
            .map_err(|e| diverged(e, t, k))?;
        let noise = if config.torque_noise > 0.0 {
            Vector4::from_fn(|_, _| config.torque_noise * rng.normal())
        } else {
            Vector4::zeros()
        };
        let computed = controller.saturate(&(cmd + noise), &mut saturation);
        let applied = if config.delay {
            pending.replace(computed).unwrap_or(computed)
        } else {
            computed
        };
        if !applied.iter().all(|v| v.is_finite()) {
            return Err(Error::Diverged {
                time: t,
                step: k,
                value: applied.amax(),
                reason: "the controller's torque is not finite",
            });
        }

        log.t[k] = t;
        put(log.theta, k, &p.theta);
        put(log.theta_dot, k, &p.theta_dot);
        put(log.theta_d, k, &r.theta);
        put(log.theta_dot_d, k, &r.theta_dot);
        put(log.theta_ddot_d, k, &r.theta_ddot);
        put(log.tau, k, &applied);
        put(log.pose, k, &pose);
        put(log.pose_dot, k, &pose_dot);
        put(log.pose_d, k, &r.pose);
        if k == config.steps {
            break;
        }

        // RK4 over [t, t + T] in `substeps` steps. Sampled: constant torque. Continuous: the
        // controller at every stage, the first stage of the first step reusing `applied`.
        for j in 0..config.substeps {
            let ts = t + j as f64 * h;
            let fail = |e| diverged(e, ts, k);
            let stage_fail = |e| match e {
                StageError::Plant(e) => diverged(e, ts, k),
                StageError::Reference(e) => e.at_sample(k),
            };
            let (k1v, k1a, k2v, k2a, k3v, k3a, k4v, k4a);
            if config.continuous {
                k1v = pose_dot;
                k1a = if j == 0 {
                    lp.rhs += 1;
                    plant_accel(model, plant, &pose, &p, &applied).map_err(fail)?
                } else {
                    lp.deriv_continuous(ts, &pose, &pose_dot, &noise)
                        .map_err(stage_fail)?
                };
                let (p2, v2) = (pose + 0.5 * h * k1v, pose_dot + 0.5 * h * k1a);
                k2v = v2;
                k2a = lp
                    .deriv_continuous(ts + 0.5 * h, &p2, &v2, &noise)
                    .map_err(stage_fail)?;
                let (p3, v3) = (pose + 0.5 * h * k2v, pose_dot + 0.5 * h * k2a);
                k3v = v3;
                k3a = lp
                    .deriv_continuous(ts + 0.5 * h, &p3, &v3, &noise)
                    .map_err(stage_fail)?;
                let (p4, v4) = (pose + h * k3v, pose_dot + h * k3a);
                k4v = v4;
                k4a = lp
                    .deriv_continuous(ts + h, &p4, &v4, &noise)
                    .map_err(stage_fail)?;
            } else {
                k1v = pose_dot;
                k1a = if j == 0 {
                    lp.rhs += 1;
                    plant_accel(model, plant, &pose, &p, &applied).map_err(fail)?
                } else {
                    lp.deriv(&pose, &pose_dot, &applied).map_err(fail)?
                };
                let (p2, v2) = (pose + 0.5 * h * k1v, pose_dot + 0.5 * h * k1a);
                k2v = v2;
                k2a = lp.deriv(&p2, &v2, &applied).map_err(fail)?;
                let (p3, v3) = (pose + 0.5 * h * k2v, pose_dot + 0.5 * h * k2a);
                k3v = v3;
                k3a = lp.deriv(&p3, &v3, &applied).map_err(fail)?;
                let (p4, v4) = (pose + h * k3v, pose_dot + h * k3a);
                k4v = v4;
                k4a = lp.deriv(&p4, &v4, &applied).map_err(fail)?;
            }
            pose += (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            pose_dot += (h / 6.0) * (k1a + 2.0 * k2a + 2.0 * k3a + k4a);
            if !(pose.iter().chain(pose_dot.iter()).all(|v| v.is_finite())) {
                return Err(Error::Diverged {
                    time: ts + h,
                    step: k,
                    value: f64::NAN,
                    reason: "the plant state is not finite",
                });
            }
        }
    }
    Ok(SimSummary {
        steps: config.steps,
        samples,
        saturation,
        rhs_evaluations: lp.rhs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_is_exact_for_quintics() {
        // p(t) = t^5 - 2 t^3 + t on a grid with dt = 0.1 from t0 = -0.3.
        let f = |t: f64| {
            [
                t.powi(5) - 2.0 * t.powi(3) + t,
                5.0 * t.powi(4) - 6.0 * t * t + 1.0,
                20.0 * t.powi(3) - 12.0 * t,
            ]
        };
        let (t0, dt, n) = (-0.3, 0.1, 7);
        let mut a = [vec![0.0; 4 * n], vec![0.0; 4 * n], vec![0.0; 4 * n]];
        for k in 0..n {
            let v = f(t0 + k as f64 * dt);
            for d in 0..3 {
                for c in 0..4 {
                    a[d][4 * k + c] = v[d] * (c + 1) as f64;
                }
            }
        }
        let r = CartesianReference::new(t0, dt, &a[0], &a[1], &a[2]).unwrap();
        for &t in &[-0.3, -0.271, 0.0, 0.05, 0.123, 0.2999, 0.3] {
            let s = r.sample(t);
            let v = f(t);
            for d in 0..3 {
                for c in 0..4 {
                    let want = v[d] * (c + 1) as f64;
                    assert!(
                        (s[d][c] - want).abs() < 1e-12,
                        "t={t} d={d}: {} vs {want}",
                        s[d][c]
                    );
                }
            }
        }
    }

    #[test]
    fn gaussian_moments_and_determinism() {
        let mut g = Gaussian::new(42);
        let n = 200_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let x = g.normal();
            s1 += x;
            s2 += x * x;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.01,
            "{mean} {var}"
        );
        let (mut a, mut b) = (Gaussian::new(7), Gaussian::new(7));
        for _ in 0..100 {
            assert_eq!(a.normal().to_bits(), b.normal().to_bits());
        }
    }
}
