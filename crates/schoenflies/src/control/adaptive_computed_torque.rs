//! Adaptive computed torque (Slotine-Li, passivity-based; `docs/simulation.md`, "Adaptive computed torque").
//!
//! With `e = theta - theta_d`, `Lambda = k_p / k_d` [1/s] and
//!
//! - `theta_dot_r = theta_dot_d - Lambda e`, `theta_ddot_r = theta_ddot_d - Lambda e_dot`,
//! - `s = e_dot + Lambda e = theta_dot - theta_dot_r`,
//!
//! the command is `tau = Y_r(theta, theta_dot, theta_dot_r, theta_ddot_r) pi_hat - K_D s + f_l`,
//! `Y_r pi = M(theta) theta_ddot_r + C(theta, theta_dot) theta_dot_r + G(theta) + f(theta_dot)`
//! (the rigid model's regressor, [`Regressor`]: friction at the measured rate), `f_l` the paper's
//! fixed term `lam (sin theta - sin theta_dot)`, and the estimate follows
//! `pi_hat_dot = -Gamma Y_r^T s - sigma (pi_hat - pi_0)`, projected onto bounds (a clamp of each
//! value to its interval), advanced once per control sample (explicit Euler over the period,
//! before the command of that sample; the stages between samples of a continuous-time run use
//! the held estimate).
//!
//! `K_D = k_d M_0` with `M_0` the controller model's `M` at the robot's home: positive
//! definite, as the passivity proof needs (in `payload` mode with a gripper signal `M_0` follows
//! the gripper: `M_0,fixed + m_g(t) M_0,part` with `m_g(t)` the gripper schedule's mass, its
//! nominal part; a part whose inertia is most of the platform's, as with a screw platform's
//! yaw, must not leave the empty robot's derivative gain ten times too high for the sampled
//! loop. Not the running estimate: fed into the gain, the estimate's bias from a filtered
//! velocity runs away. `V_dot` below holds for any `K_D(t) > 0`), and with the gains of computed torque
//! (`k_p` [1/s^2], `k_d` [1/s]: with a perfect model near home every joint error obeys
//! `(p + k_d)(p + k_p/k_d) e = 0`, i.e. `e'' + (k_d + k_p/k_d) e' + k_p e = 0`). The paper's
//! gains are the defaults. With `V = 1/2 s^T M s + 1/2 pi~^T Gamma^-1 pi~` and `sigma = 0`,
//! `V_dot = -s^T K_D s <= 0` because `M_dot - 2 C` is skew-symmetric for the assembler's
//! factorisation `C theta_dot = sum_k J_k^T W_k Jdot_k theta_dot` (tested).
//!
//! What adapts ([`Adapt`], option `adapt`):
//!
//! - `payload` (the default): one value, the payload mass `m_hat` [kg], whose column is
//!   `ee_payload_mass`'s; the rest of the model is the controller's, fixed. With a gripper
//!   signal (option `gripper`, a [`PayloadSchedule`]) the column is multiplied by
//!   `holding(t)` (1 while the schedule's mass is > 0, else 0): the estimate is then the
//!   part's mass, a constant over cycles, instead of a value chasing a mass that jumps twice
//!   a cycle. The default because it is the uncertainty of pick-and-place, every cycle excites
//!   it (its gravity torque alone), it has no neutral direction, and it costs four assemblies.
//! - `base`: the base parameters of the rigid model + friction, `beta = pi_b + K pi_d`,
//!   found at construction by a pivoted QR of the regressor at random states (as
//!   `identify/parameters.py` does): `Y pi = Y_b beta`; each base parameter is named after
//!   its column and the dependent parameters it absorbs.
//!
//! `Gamma = diag(gamma_j / rms_j^2)` with `rms_j` [N m per unit] the RMS of parameter `j`'s
//! column at the random states: `gamma` [N m/rad] is the gain on the normalised parameter
//! `rms_j pi_j` [N m], so one scalar suits parameters of every unit (or the option `gamma`: one
//! per adapted parameter). Leakage `sigma` [1/s] (sigma-modification toward the initial estimate)
//! makes a direction the cycle does not excite decay instead of drifting (a Floquet multiplier
//! `exp(-sigma T_cycle)` instead of 1, `sf.stability`); it biases the estimate by about
//! `sigma / (sigma + adaptation rate)` of the initial error.
//!
//! Bounds: physical parameters `>= 0` (masses, first moments, inertias, friction: the bounds
//! `identify` uses) or the option `bounds` (`(name, low, high)`: a physical parameter of
//! [`PARAMETER_NAMES`] for `base`, `"payload"` [kg] for `payload`); a base parameter's interval
//! is the range of `pi_b + K pi_d` over the box. Bounds that exclude the initial parameters are an
//! error naming the parameter. `pi_0` is the controller's model (mass model and friction
//! compensation, its payload). Nothing allocates after construction.

use nalgebra::{DMatrix, Matrix4, Vector4};

use super::{
    tracking_error, Compensation, ControlInput, ControlLaw, ControllerModel, GainSpec, Gains,
    LawOptions, LawSpec, OptionKind, OptionSpec, OptionValue, Reference,
};
use crate::config::Configuration;
use crate::dynamics::payload::ON_BOUNDARY;
use crate::dynamics::regressor::{
    ReferenceMotion, Regressor, RegressorRow, CARRIER_MASS, EE_MASS, N_PARAMS, PARAMETER_NAMES,
    PARAMETER_UNITS,
};
use crate::dynamics::{DistalModel, Friction, MassModel, PayloadSchedule, RigidOptions};
use crate::error::{Error, Result};
use crate::kinematics::Model;
use crate::params::{SubPlatform, N_LIMBS};

/// What the law adapts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Adapt {
    /// The payload mass only.
    Payload,
    /// The base parameters of the rigid model + friction.
    Base,
}

crate::named_enum!(Adapt, "adapt", "expected \"payload\" or \"base\"", {
    Payload => "payload",
    Base => "base",
});

/// Random states of the construction (regressor columns' RMS, base parameters).
const STATES: usize = 60;
/// Relative pivot below which a pivoted column of the scaled regressor is dependent (as
/// `identify/parameters.py`'s `RANK_TOLERANCE`).
const RANK_TOLERANCE: f64 = 1e-7;

/// The registration of `adaptive_computed_torque`.
pub(super) const SPEC: LawSpec = LawSpec {
    name: "adaptive_computed_torque",
    short: "act",
    title: "adaptive computed torque",
    summary: "Slotine-Li: Y_r pi_hat - K_D s, pi_hat' = -Gamma Y_r^T s - sigma (pi_hat - pi_0), \
              projected onto bounds",
    model_based: true,
    friction: Compensation::Params,
    gains: &[
        GainSpec::optional("kp", "1/s^2", 955.0),
        GainSpec::optional("kd", "1/s", 1000.0),
        GainSpec::optional("gamma", "N m/rad", 100.0),
        GainSpec::optional("sigma", "1/s", 0.0),
        GainSpec::optional("lam", "N m", 0.0),
    ],
    options: &[
        OptionSpec {
            name: "adapt",
            kind: OptionKind::Text,
            unit: "",
            doc: "what adapts: \"payload\" (default) or \"base\" (the base parameters)",
        },
        OptionSpec {
            name: "gamma",
            kind: OptionKind::Numbers,
            unit: "N m/rad",
            doc: "one adaptation gain per adapted parameter (instead of the scalar gain), each > 0",
        },
        OptionSpec {
            name: "bounds",
            kind: OptionKind::Bounds,
            unit: "SI",
            doc: "(low, high) by name: physical parameters (default (0, inf)) or, adapting the \
                  payload, \"payload\" [kg]",
        },
        OptionSpec {
            name: "gripper",
            kind: OptionKind::Schedule,
            unit: "kg",
            doc: "the gripper's signal: the payload column is used while its mass is > 0",
        },
    ],
    build: |g, m, o| Ok(Box::new(AdaptiveComputedTorque::new(g, m, o)?)),
};

/// Adaptive computed torque (see the module docs). State: the estimate.
#[derive(Clone, Debug)]
pub struct AdaptiveComputedTorque {
    model: ControllerModel,
    regressor: Regressor,
    adapt: Adapt,
    lam_s: f64,
    k_d: Matrix4<f64>,
    /// Payload mode: `k_d M_0` of the model without the part, and of one kilogram of it:
    /// with a gripper signal `K_D = k_d (M_0,fixed + m_g(t) M_0,part)`, `m_g(t)` the gripper
    /// schedule's mass (its nominal part).
    k_d_fixed: Matrix4<f64>,
    k_d_part: Matrix4<f64>,
    /// Payload mode: the controller's model without its payload (mass and inertia); friction
    /// fixed (its viscous and Coulomb terms and the lambda term).
    fixed: MassModel,
    /// Payload mode: one kilogram of the part, moving with the carrier and, in a model with
    /// yaw inertia (the rigid one), turning with `phi` with the robot file's inertia per kilogram
    /// (`payload_inertia / payload`, the rule of a scheduled payload,
    /// [`scheduled_params`](crate::dynamics::payload::scheduled_params)).
    part: MassModel,
    fixed_friction: Friction,
    gripper: Option<PayloadSchedule>,
    /// Number of adapted values; their physical columns (base mode).
    n: usize,
    columns: [usize; N_PARAMS],
    gain: [f64; N_PARAMS],
    sigma: f64,
    lower: [f64; N_PARAMS],
    upper: [f64; N_PARAMS],
    initial: [f64; N_PARAMS],
    estimate: [f64; N_PARAMS],
    names: Vec<String>,
}

/// The bounds option: `(index, low, high)` per entry, the index into `names`; an unknown
/// name, a NaN bound or `low > high` is an `Error::Parameter` with key `bounds` (`value` = the
/// entry's index, or the bad bound).
fn bounds_of(o: &LawOptions, names: &[&str]) -> Result<Vec<(usize, f64, f64)>> {
    let Some(OptionValue::Bounds(b)) = o.get("bounds") else {
        return Ok(Vec::new());
    };
    let mut out = Vec::with_capacity(b.len());
    for (index, (name, lo, hi)) in b.iter().enumerate() {
        let Some(k) = names.iter().position(|n| n == name) else {
            return Err(Error::Parameter {
                key: "bounds",
                limb: None,
                value: index as f64,
                reason: "not a parameter this law adapts (value = the entry's index): the \
                         physical parameters, or \"payload\" with adapt = \"payload\"",
            });
        };
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(Error::Parameter {
                key: "bounds",
                limb: None,
                value: if lo.is_nan() { *lo } else { *hi },
                reason: "a bound is not a number or low > high (value = the bad bound)",
            });
        }
        out.push((k, *lo, *hi));
    }
    Ok(out)
}

/// The physical parameters of a controller's mass model and friction (the rigid model's
/// parameterisation, [`Regressor::parameters`]'s order): `Y pi` is its inverse dynamics with
/// viscous and Coulomb friction. With the distal representation the model has.
fn parameters_of(
    model: &Model,
    mm: &MassModel,
    friction: &Friction,
) -> ([f64; N_PARAMS], DistalModel) {
    let slender = mm.link_mid_mass.iter().any(|&m| m != 0.0);
    let distal = if slender {
        DistalModel::SlenderRod
    } else {
        DistalModel::EndMasses
    };
    let b = mm.arm_length;
    let mut pi = [0.0; N_PARAMS];
    let (mut slider, mut carrier) = (mm.slider_mass, mm.carrier_mass);
    for i in 0..N_LIMBS {
        let md = if slender {
            1.5 * mm.link_mid_mass[i]
        } else {
            2.0 * mm.elbow_mass[i]
        };
        let end = if slender { md / 6.0 } else { 0.5 * md };
        pi[i] = mm.joint_inertia(i) - end * b * b;
        pi[N_LIMBS + i] = mm.arm_moment(i) - end * b;
        pi[2 * N_LIMBS + i] = md;
        match model.params.limbs[i].platform {
            SubPlatform::Slider => slider -= end,
            SubPlatform::Carrier => carrier -= end,
        }
        pi[16 + i] = friction.viscous[i];
        pi[20 + i] = friction.coulomb[i];
    }
    pi[12] = slider;
    pi[CARRIER_MASS] = model.params.mass.carrier_mass;
    pi[EE_MASS] = carrier - model.params.mass.carrier_mass;
    pi[15] = mm.yaw_inertia;
    (pi, distal)
}

/// The payload [kg] a controller's mass model assumes: the robot's plus the carrier-mass
/// difference from the robot's own model of that kind (rigid if its arms and links are the
/// rigid model's, else lumped).
fn payload_of(model: &Model, mm: &MassModel) -> f64 {
    let rigid = MassModel::rigid(model, RigidOptions::default());
    let own = if mm.link_mid_mass == rigid.link_mid_mass && mm.axis_inertia == rigid.axis_inertia {
        rigid
    } else {
        MassModel::lumped(model)
    };
    model.params.mass.payload + (mm.carrier_mass - own.carrier_mass)
}

/// A small deterministic generator (xorshift64*) of numbers in `[-1, 1)`.
struct Random(u64);

impl Random {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// The regressor `Y` (4 STATES x 24) at random usable states near home: poses within
/// (+-80, +-80, +-40) mm and +-30 deg of home, rates within 2 rad/s, accelerations within
/// 20 rad/s^2.
fn random_regressor(reg: &Regressor) -> Result<DMatrix<f64>> {
    let model = reg.model();
    let mut rng = Random(0x9e37_79b9_7f4a_7c15);
    let mut w = DMatrix::zeros(N_LIMBS * STATES, N_PARAMS);
    let mut k = 0;
    for _ in 0..20 * STATES {
        if k == STATES {
            break;
        }
        let d = Vector4::new(
            0.08 * rng.next(),
            0.08 * rng.next(),
            0.04 * rng.next(),
            0.52 * rng.next(),
        );
        let Ok(cfg) = Configuration::at_pose(model, &(model.home + d), model.params.mode) else {
            continue;
        };
        let qd = Vector4::from_fn(|_, _| 2.0 * rng.next());
        let qdd = Vector4::from_fn(|_, _| 20.0 * rng.next());
        let y = reg.row_at(&cfg, &qd, &qdd);
        w.view_mut((N_LIMBS * k, 0), (N_LIMBS, N_PARAMS))
            .copy_from(&y);
        k += 1;
    }
    if k < STATES {
        return Err(Error::Invalid {
            key: "controller_robot",
            limb: None,
            reason: "too few reachable states near home to find the base parameters",
        });
    }
    Ok(w)
}

impl AdaptiveComputedTorque {
    /// The law from the registry's gains (`kp`, `kd`, `gamma`, `sigma`, `lam`), the controller's
    /// model and the options (see the module docs). Errors name the value: `kp`, `kd` not > 0;
    /// `gamma` not > 0 (or the wrong number of them); `adapt` unknown; `bounds` naming no
    /// adapted parameter, NaN or reversed; bounds that exclude the initial value (the
    /// parameter's name as key: a physical name, or `payload`).
    pub fn new(g: &Gains, cm: &ControllerModel, o: &LawOptions) -> Result<AdaptiveComputedTorque> {
        let (kp, kd, gamma, sigma, lam) = (g.get(0), g.get(1), g.get(2), g.get(3), g.get(4));
        for (key, v) in [("kp", kp), ("kd", kd), ("gamma", gamma)] {
            if !(v > 0.0) {
                return Err(Error::Parameter {
                    key,
                    limb: None,
                    value: v,
                    reason: "must be > 0 (adaptive computed torque: Lambda = kp/kd, K_D = kd M_0 \
                             and Gamma must be positive definite)",
                });
            }
        }
        let adapt = match o.get("adapt") {
            Some(OptionValue::Text(t)) => t.parse::<Adapt>()?,
            _ => Adapt::Payload,
        };
        let model = &cm.model;
        let (pi0, distal) = parameters_of(model, &cm.mass, &cm.friction);
        let regressor = Regressor::new(model, RigidOptions { distal });
        let w = random_regressor(&regressor)?;
        let rms: Vec<f64> = (0..N_PARAMS)
            .map(|j| (w.column(j).norm_squared() / w.nrows() as f64).sqrt())
            .collect();

        let mut lower = [0.0; N_PARAMS];
        let mut upper = [f64::INFINITY; N_PARAMS];
        let mut payload_bounds = (0.0, f64::INFINITY);
        match adapt {
            Adapt::Payload => {
                for (_, l, h) in bounds_of(o, &["payload"])? {
                    payload_bounds = (l, h);
                }
            }
            Adapt::Base => {
                for (k, l, h) in bounds_of(o, &PARAMETER_NAMES)? {
                    (lower[k], upper[k]) = (l, h);
                }
            }
        }
        let mut columns = [0usize; N_PARAMS];
        let mut initial = [0.0; N_PARAMS];
        let (mut lo, mut hi) = ([0.0; N_PARAMS], [f64::INFINITY; N_PARAMS]);
        let mut scale = [1.0; N_PARAMS];
        let mut names = Vec::new();
        let n;
        if cm.schedule.is_some() {
            // The law estimates the payload: a model that follows a schedule would be a second,
            // silently ignored, payload. The gripper's signal is the law's own option.
            return Err(Error::Invalid {
                key: "controller_payload",
                limb: None,
                reason: "adaptive computed torque estimates the payload: give the gripper's \
                         schedule as its option `gripper`, and the initial estimate as a \
                         number (controller_payload = kg), not a schedule",
            });
        }
        let payload0 = payload_of(model, &cm.mass);
        match adapt {
            Adapt::Payload => {
                n = 1;
                columns[0] = EE_MASS;
                initial[0] = payload0;
                scale[0] = rms[EE_MASS];
                let (l, h) = payload_bounds;
                if !(l <= payload0 && payload0 <= h) {
                    return Err(Error::Parameter {
                        key: "payload",
                        limb: None,
                        value: payload0,
                        reason: "the bounds exclude the controller's payload [kg] (the initial \
                                 estimate, the value)",
                    });
                }
                (lo[0], hi[0]) = (l, h);
                names.push("law.payload".to_string());
            }
            Adapt::Base => {
                for k in 0..N_PARAMS {
                    if !(lower[k] <= pi0[k] && pi0[k] <= upper[k]) {
                        return Err(Error::Parameter {
                            key: PARAMETER_NAMES[k],
                            limb: None,
                            value: pi0[k],
                            reason: "the bounds exclude the nominal (initial) value of this \
                                     parameter (the value; SI units)",
                        });
                    }
                }
                // Columns that move something, scaled to unit norm; pivoted QR.
                let used: Vec<usize> = (0..N_PARAMS).filter(|&j| rms[j] > 0.0).collect();
                let mut s = DMatrix::zeros(w.nrows(), used.len());
                for (c, &j) in used.iter().enumerate() {
                    s.set_column(c, &(w.column(j) / rms[j]));
                }
                let qr = s.clone().col_piv_qr();
                let r = qr.r();
                let mut order: Vec<usize> = (0..used.len()).collect();
                {
                    // The pivot order: the permutation applied to the column indices.
                    let mut idx = DMatrix::from_fn(1, used.len(), |_, c| c as f64);
                    qr.p().permute_columns(&mut idx);
                    for (c, x) in idx.iter().enumerate() {
                        order[c] = *x as usize;
                    }
                }
                let d0 = r[(0, 0)].abs();
                let rank = (0..used.len().min(r.nrows()))
                    .take_while(|&c| r[(c, c)].abs() > RANK_TOLERANCE * d0)
                    .count();
                let mut base: Vec<usize> = order[..rank].iter().map(|&c| used[c]).collect();
                base.sort_unstable();
                let mut dep: Vec<usize> = order[rank..].iter().map(|&c| used[c]).collect();
                dep.sort_unstable();
                let wb = DMatrix::from_fn(w.nrows(), base.len(), |r, c| w[(r, base[c])]);
                let wd = DMatrix::from_fn(w.nrows(), dep.len(), |r, c| w[(r, dep[c])]);
                let kmat = if dep.is_empty() {
                    DMatrix::zeros(base.len(), 0)
                } else {
                    wb.clone()
                        .svd(true, true)
                        .solve(&wd, 1e-12)
                        .map_err(|_| Error::Invalid {
                            key: "controller_robot",
                            limb: None,
                            reason: "the base parameters could not be found",
                        })?
                };
                let kmax = kmat.amax().max(1.0);
                n = base.len();
                for (jb, &k) in base.iter().enumerate() {
                    columns[jb] = k;
                    scale[jb] = rms[k];
                    let (mut b0, mut l, mut h) = (pi0[k], lower[k], upper[k]);
                    let mut name = PARAMETER_NAMES[k].to_string();
                    for (jd, &d) in dep.iter().enumerate() {
                        let c = kmat[(jb, jd)];
                        if c.abs() < 1e-9 * kmax {
                            continue;
                        }
                        let c = (c * 1e12).round() / 1e12;
                        b0 += c * pi0[d];
                        let (a, z) = (c * lower[d], c * upper[d]);
                        l += a.min(z);
                        h += a.max(z);
                        if c == 1.0 {
                            name.push_str(&format!("+{}", PARAMETER_NAMES[d]));
                        } else {
                            name.push_str(&format!("{c:+}*{}", PARAMETER_NAMES[d]));
                        }
                    }
                    initial[jb] = b0;
                    lo[jb] = if l.is_nan() { f64::NEG_INFINITY } else { l };
                    hi[jb] = if h.is_nan() { f64::INFINITY } else { h };
                    names.push(format!("law.{name}"));
                }
            }
        }
        let mut gain = [0.0; N_PARAMS];
        match o.get("gamma") {
            Some(OptionValue::Numbers(v)) => {
                if v.len() != n {
                    return Err(Error::Parameter {
                        key: "gamma",
                        limb: None,
                        value: v.len() as f64,
                        reason: "needs one gain per adapted parameter (1 for adapt = \"payload\", \
                                 one per base parameter for \"base\"; value = how many were given)",
                    });
                }
                for (j, &x) in v.iter().enumerate() {
                    if !(x > 0.0 && x.is_finite()) {
                        return Err(Error::Parameter {
                            key: "gamma",
                            limb: None,
                            value: x,
                            reason: "every adaptation gain must be finite and > 0 (Gamma \
                                     positive definite)",
                        });
                    }
                    gain[j] = x / (scale[j] * scale[j]);
                }
            }
            _ => {
                for j in 0..n {
                    gain[j] = gamma / (scale[j] * scale[j]);
                }
            }
        }
        // K_D = kd M_0, M_0 the model's M at home.
        let home = Configuration::at_pose(model, &model.home, model.params.mode)?;
        let m0 = model.dynamics_terms(&cm.mass, &home, &Vector4::zeros()).m;
        // The part's yaw inertia per kilogram, as a scheduled payload has it; a model without
        // yaw inertia (the lumped one) has none. The model's own payload inertia is the file's.
        let pm = &model.params.mass;
        let per_kg = if cm.mass.yaw_inertia > 0.0 && pm.payload > 0.0 {
            pm.payload_inertia / pm.payload
        } else {
            0.0
        };
        let own_inertia = if per_kg > 0.0 {
            pm.payload_inertia
        } else {
            0.0
        };
        let fixed = cm
            .mass
            .with_payload_change(-payload0, -own_inertia, &model.platform);
        let part =
            MassModel::platform_only(model).with_payload_change(1.0, per_kg, &model.platform);
        let mut fixed_friction = cm.friction;
        fixed_friction.lambda = lam;
        Ok(AdaptiveComputedTorque {
            model: *cm,
            regressor,
            adapt,
            lam_s: kp / kd,
            k_d: kd * m0,
            k_d_fixed: kd * model.dynamics_terms(&fixed, &home, &Vector4::zeros()).m,
            k_d_part: kd * model.dynamics_terms(&part, &home, &Vector4::zeros()).m,
            fixed,
            part,
            fixed_friction,
            gripper: match o.get("gripper") {
                Some(OptionValue::Schedule(s)) => Some(**s),
                _ => None,
            },
            n,
            columns,
            gain,
            sigma,
            lower: lo,
            upper: hi,
            initial,
            estimate: initial,
            names,
        })
    }

    /// What adapts.
    pub fn adapt(&self) -> Adapt {
        self.adapt
    }

    /// The current estimate (one value per adapted parameter, [`ControlLaw::state_names`]).
    pub fn estimate(&self) -> &[f64] {
        &self.estimate[..self.n]
    }

    /// The diagonal of `Gamma` (SI, per parameter).
    pub fn gamma(&self) -> &[f64] {
        &self.gain[..self.n]
    }

    /// The bounds of each adapted value (low, high).
    pub fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.lower[..self.n], &self.upper[..self.n])
    }

    /// `K_D` [N m s/rad].
    pub fn k_d(&self) -> &Matrix4<f64> {
        &self.k_d
    }

    /// `Lambda = kp / kd` [1/s].
    pub fn lambda_s(&self) -> f64 {
        self.lam_s
    }

    /// The physical columns of the base parameters (base mode) or `[ee_payload_mass]`.
    pub fn columns(&self) -> &[usize] {
        &self.columns[..self.n]
    }

    /// The gripper's `holding(t)`: 1 while the gripper schedule's mass is > 0 (always 1
    /// without one).
    #[inline]
    fn holding(&self, t: f64) -> f64 {
        match &self.gripper {
            Some(s) if s.mass_at(t) <= 0.0 => 0.0,
            _ => 1.0,
        }
    }
}

/// The time at which the gripper's schedule is read for the sample at `input.t`: nudged by
/// [`ON_BOUNDARY`] of a period, as the plant's and a scheduled model's
/// ([`ScheduledMass::at`](crate::dynamics::ScheduledMass::at)), so all switch at the same sample
/// although `t0 + k T` and the schedule's instants are both rounded.
#[inline]
fn gripper_time(input: &ControlInput<'_>) -> f64 {
    input.t + ON_BOUNDARY * input.period
}

impl ControlLaw for AdaptiveComputedTorque {
    fn name(&self) -> &'static str {
        SPEC.name
    }

    #[inline]
    fn command(&mut self, input: &ControlInput<'_>, r: &Reference) -> Result<Vector4<f64>> {
        let st = &input.state;
        let owned;
        let cfg = match input.configuration {
            Some(cfg) => cfg,
            None => {
                owned = Configuration::from_consistent(&self.model.model, &st.pose, &st.theta)?;
                &owned
            }
        };
        let (e, e_dot) = tracking_error(st, r);
        let lam = self.lam_s;
        let s = e_dot + lam * e;
        let qd_r = r.theta_dot - lam * e;
        let qdd_r = r.theta_ddot - lam * e_dot;
        let kin = cfg.kinematics();
        let n = self.n;
        let dt = input.period;
        let tau = match self.adapt {
            Adapt::Payload => {
                let model = self.regressor.model();
                let motion = ReferenceMotion::new(model, kin, &st.theta_dot, &qd_r, &qdd_r);
                let held = self.holding(gripper_time(input));
                let col = motion.torque(model, &self.part, kin) * held;
                // K_D follows the gripper's schedule (its nominal part), not the running estimate:
                // fed back into the gain, the estimate's bias from the velocity filter's lag runs
                // away (measured: 2 kg -> 200 kg in 8 cycles on the prototype's drive).
                let k_d = match &self.gripper {
                    Some(g) => self.k_d_fixed + self.k_d_part * g.mass_at(gripper_time(input)),
                    None => self.k_d,
                };
                if input.sample {
                    let x = self.estimate[0];
                    let dx = -self.gain[0] * col.dot(&s) - self.sigma * (x - self.initial[0]);
                    self.estimate[0] = (x + dt * dx).clamp(self.lower[0], self.upper[0]);
                }
                return Ok(motion.torque(model, &self.fixed, kin)
                    + self
                        .fixed_friction
                        .torque_sin(&kin.sin_theta, &st.theta_dot)
                    + col * self.estimate[0]
                    - k_d * s);
            }
            Adapt::Base => {
                let mut y = RegressorRow::zeros();
                self.regressor.reference_columns_at(
                    cfg,
                    &st.theta_dot,
                    &qd_r,
                    &qdd_r,
                    &self.columns[..n],
                    &mut y,
                );
                if input.sample {
                    for j in 0..n {
                        let x = self.estimate[j];
                        let dx = -self.gain[j] * y.column(j).dot(&s)
                            - self.sigma * (x - self.initial[j]);
                        self.estimate[j] = (x + dt * dx).clamp(self.lower[j], self.upper[j]);
                    }
                }
                let mut tau = Friction::paper(self.fixed_friction.lambda)
                    .torque_sin(&kin.sin_theta, &st.theta_dot);
                for j in 0..n {
                    tau += y.column(j) * self.estimate[j];
                }
                tau
            }
        };
        Ok(tau - self.k_d * s)
    }

    fn reset(&mut self) {
        self.estimate = self.initial;
    }

    fn state_len(&self) -> usize {
        self.n
    }

    fn state_names(&self) -> Vec<(String, &'static str)> {
        (0..self.n)
            .map(|j| {
                let unit = match self.adapt {
                    Adapt::Payload => "kg",
                    Adapt::Base => PARAMETER_UNITS[self.columns[j]],
                };
                (self.names[j].clone(), unit)
            })
            .collect()
    }

    fn save_state(&self, out: &mut [f64]) {
        out.copy_from_slice(&self.estimate[..self.n]);
    }

    fn load_state(&mut self, x: &[f64]) {
        self.estimate[..self.n].copy_from_slice(x);
    }

    fn needs_pose(&self) -> bool {
        true
    }

    fn model(&self) -> Option<&Model> {
        Some(&self.model.model)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{input, setup};
    use super::super::{build, build_with, tracking_error};
    use super::*;
    use crate::dynamics::regressor::VISCOUS;

    fn states(model: &Model, n: usize) -> Vec<(Configuration, Vector4<f64>, Vector4<f64>)> {
        let mut rng = Random(7);
        let mut out = Vec::new();
        while out.len() < n {
            let d = Vector4::new(
                0.06 * rng.next(),
                0.06 * rng.next(),
                0.03 * rng.next(),
                0.4 * rng.next(),
            );
            if let Ok(c) = Configuration::at_pose(model, &(model.home + d), model.params.mode) {
                let a = Vector4::from_fn(|_, _| 2.0 * rng.next());
                let b = Vector4::from_fn(|_, _| 2.0 * rng.next());
                out.push((c, a, b));
            }
        }
        out
    }

    /// `Y_r(q, qd, qd, qdd) = Y(q, qd, qdd)` for every column (polarisation of the assembler's
    /// `C theta_dot`), and the controller model's `pi_0` reproduces its inverse dynamics.
    #[test]
    fn the_reference_regressor_at_the_rates_is_the_regressor() {
        let (model, ..) = setup();
        let all: Vec<usize> = (0..N_PARAMS).collect();
        for distal in [DistalModel::SlenderRod, DistalModel::EndMasses] {
            let reg = Regressor::new(&model, RigidOptions { distal });
            for (cfg, qd, qdd) in states(&model, 20) {
                let y = reg.row_at(&cfg, &qd, &qdd);
                let mut yr = RegressorRow::zeros();
                reg.reference_columns_at(&cfg, &qd, &qd, &qdd, &all, &mut yr);
                assert!(
                    (y - yr).amax() < 1e-12 * y.amax().max(1.0),
                    "{}",
                    (y - yr).amax()
                );
                // A subset of columns, compacted.
                let some = [3, EE_MASS, VISCOUS + 1, 23];
                let mut ys = RegressorRow::zeros();
                reg.reference_columns_at(&cfg, &qd, &qd, &qdd, &some, &mut ys);
                for (c, &k) in some.iter().enumerate() {
                    assert_eq!(ys.column(c), yr.column(k));
                }
            }
        }
        for rigid in [false, true] {
            let cm = ControllerModel::new(&model, Some(1.7), rigid, Compensation::Params).unwrap();
            let (pi, distal) = parameters_of(&model, &cm.mass, &cm.friction);
            let reg = Regressor::new(&model, RigidOptions { distal });
            let mut f = cm.friction;
            f.lambda = 0.0;
            for (cfg, qd, qdd) in states(&model, 10) {
                let id = model.inverse_dynamics(&cm.mass, &f, &cfg, &qd, &qdd);
                let y = reg.row_at(&cfg, &qd, &qdd);
                let tau = y * nalgebra::SVector::<f64, N_PARAMS>::from_column_slice(&pi);
                assert!((tau - id).amax() < 1e-10, "rigid {rigid}: {tau} vs {id}");
            }
            assert!(
                (payload_of(&model, &cm.mass) - 1.7).abs() < 1e-12,
                "rigid {rigid}"
            );
        }
    }

    /// `C(q, qd) x = [c(qd + x) - c(qd - x)] / 4` is bilinear and symmetric, and
    /// `x^T (M_dot - 2 C) x = 0` with `M_dot` by central differences along the motion.
    #[test]
    fn m_dot_minus_two_c_is_skew_symmetric() {
        let (model, ..) = setup();
        let mm = MassModel::rigid(&model, RigidOptions::default());
        let c_of = |cfg: &Configuration, qd: &Vector4<f64>, x: &Vector4<f64>| {
            let mo = ReferenceMotion::new(&model, cfg.kinematics(), qd, x, &Vector4::zeros());
            mo.torque(&model, &mm, cfg.kinematics())
                - model.dynamics_terms(&mm, cfg, &Vector4::zeros()).g
        };
        for (cfg, qd, x) in states(&model, 10) {
            // Symmetric: C(q, a) b = C(q, b) a.
            let (ab, ba) = (c_of(&cfg, &qd, &x), c_of(&cfg, &x, &qd));
            assert!((ab - ba).amax() < 1e-10 * ab.amax().max(1.0));
            let h = 1e-6;
            let at = |s: f64| {
                let th = cfg.theta() + s * qd;
                let pose = model
                    .forward_kinematics(&th, Some(cfg.pose()), model.params.mode)
                    .unwrap();
                let c = Configuration::from_consistent(&model, &pose, &th).unwrap();
                model.dynamics_terms(&mm, &c, &Vector4::zeros()).m
            };
            let m_dot = (at(h) - at(-h)) / (2.0 * h);
            let q = x.dot(&(m_dot * x)) - 2.0 * x.dot(&c_of(&cfg, &qd, &x));
            let size = x.dot(&(m_dot * x)).abs().max(1e-3);
            assert!(
                q.abs() < 1e-6 * size,
                "x^T (Mdot - 2C) x = {q} (x^T Mdot x {size})"
            );
            // And C qd is the assembler's own velocity term.
            let c = model.dynamics_terms(&mm, &cfg, &qd).c;
            assert!((c_of(&cfg, &qd, &qd) - c).amax() < 1e-12 * c.amax().max(1.0));
        }
    }

    /// With `e = 0` the command is the model's inverse dynamics (as computed torque's) and the
    /// estimate does not move; a stage between samples does not advance it.
    #[test]
    fn on_the_reference_it_is_inverse_dynamics() {
        let (model, state, r) = setup();
        for rigid in [false, true] {
            let cm = ControllerModel::new(&model, None, rigid, Compensation::Params).unwrap();
            let mut ct = build("computed_torque", &[("lam", 0.0)], &cm).unwrap();
            for adapt in ["payload", "base"] {
                let o = LawOptions(vec![("adapt".into(), OptionValue::Text(adapt.into()))]);
                let mut law = build_with(SPEC.name, &[], &cm, &o).unwrap();
                let mut x0 = vec![0.0; law.state_len()];
                law.save_state(&mut x0);
                let tau = law.command(&input(state), &r).unwrap();
                let want = ct.command(&input(state), &r).unwrap();
                assert!((tau - want).amax() < 1e-10, "{adapt}: {tau} vs {want}");
                let mut x1 = vec![0.0; law.state_len()];
                law.save_state(&mut x1);
                assert_eq!(x0, x1, "{adapt}");
            }
        }
        // Off the reference: the estimate moves at samples only, and reset restores it.
        let cm = ControllerModel::new(&model, None, true, Compensation::Params).unwrap();
        let mut law = build(SPEC.name, &[], &cm).unwrap();
        let mut off = state;
        off.theta[1] += 1e-3;
        let mut inp = input(off);
        inp.sample = false;
        let mut x = [0.0];
        law.command(&inp, &r).unwrap();
        law.save_state(&mut x);
        assert_eq!(x[0], model.params.mass.payload);
        inp.sample = true;
        law.command(&inp, &r).unwrap();
        law.save_state(&mut x);
        assert_ne!(x[0], model.params.mass.payload);
        law.reset();
        law.save_state(&mut x);
        assert_eq!(x[0], model.params.mass.payload);
        let _ = tracking_error(&off, &r);
    }

    #[test]
    fn bad_input_is_named() {
        let (model, ..) = setup();
        let cm = ControllerModel::new(&model, None, true, Compensation::Params).unwrap();
        let key = |g: &[(&str, f64)], o: Vec<(&str, OptionValue)>| {
            let o = LawOptions(o.into_iter().map(|(k, v)| (k.to_string(), v)).collect());
            match build_with(SPEC.name, g, &cm, &o) {
                Err(Error::Parameter { key, .. } | Error::Invalid { key, .. }) => key,
                Err(e) => panic!("{e:?}"),
                Ok(_) => panic!("accepted"),
            }
        };
        let num = |v: &[f64]| OptionValue::Numbers(v.to_vec());
        let bounds = |b: &[(&str, f64, f64)]| {
            OptionValue::Bounds(b.iter().map(|(n, l, h)| (n.to_string(), *l, *h)).collect())
        };
        assert_eq!(key(&[("gamma", 0.0)], vec![]), "gamma");
        assert_eq!(key(&[("gamma", -1.0)], vec![]), "gamma");
        assert_eq!(key(&[("gamma", f64::NAN)], vec![]), "gamma");
        assert_eq!(key(&[("kd", 0.0)], vec![]), "kd");
        assert_eq!(key(&[], vec![("gamma", num(&[1.0, 2.0]))]), "gamma");
        assert_eq!(key(&[], vec![("gamma", num(&[0.0]))]), "gamma");
        assert_eq!(key(&[], vec![("gamma", num(&[f64::NAN]))]), "gamma");
        assert_eq!(
            key(&[], vec![("adapt", OptionValue::Text("all".into()))]),
            "adapt"
        );
        assert_eq!(key(&[], vec![("adapt", num(&[1.0]))]), "options");
        assert_eq!(key(&[], vec![("nope", num(&[1.0]))]), "options");
        assert_eq!(
            key(&[], vec![("bounds", bounds(&[("payload", 2.0, 3.0)]))]),
            "payload"
        );
        assert_eq!(
            key(&[], vec![("bounds", bounds(&[("payload", 2.0, 0.0)]))]),
            "bounds"
        );
        assert_eq!(
            key(&[], vec![("bounds", bounds(&[("slider_mass", 0.0, 1.0)]))]),
            "bounds"
        );
        let base = || ("adapt", OptionValue::Text("base".into()));
        let b = bounds(&[("slider_mass", 0.0, 0.01)]); // below the slider's mass
        assert_eq!(key(&[], vec![base(), ("bounds", b)]), "slider_mass");
        let b = bounds(&[("distal_mass_1", f64::NAN, 1.0)]);
        assert_eq!(key(&[], vec![base(), ("bounds", b)]), "bounds");
        assert_eq!(
            key(
                &[],
                vec![base(), ("bounds", bounds(&[("payload", 0.0, 3.0)]))]
            ),
            "bounds"
        );
        // Other laws have no options.
        let o = LawOptions(vec![("adapt".into(), OptionValue::Text("base".into()))]);
        assert!(matches!(
            build_with("computed_torque", &[], &cm, &o),
            Err(Error::Parameter { key: "options", .. })
        ));
    }

    /// Base mode: the base parameters reproduce the model (`Y_b beta_0 = Y pi_0`), their bounds
    /// contain `beta_0`, the names say which parameters each absorbs.
    #[test]
    fn base_parameters_reproduce_the_model() {
        let (model, ..) = setup();
        let cm = ControllerModel::new(&model, None, true, Compensation::Params).unwrap();
        let o = LawOptions(vec![("adapt".into(), OptionValue::Text("base".into()))]);
        let g = super::super::resolve_gains(&SPEC, &[], &cm).unwrap();
        let law = AdaptiveComputedTorque::new(&g, &cm, &o).unwrap();
        let n = law.state_len();
        assert!(n < N_PARAMS && n > 8, "{n} base parameters");
        let (pi, _) = parameters_of(&model, &cm.mass, &cm.friction);
        let pi = nalgebra::SVector::<f64, N_PARAMS>::from_column_slice(&pi);
        for (cfg, qd, qdd) in states(&model, 10) {
            let y = law.regressor.row_at(&cfg, &qd, &qdd);
            let mut yb = RegressorRow::zeros();
            law.regressor
                .reference_columns_at(&cfg, &qd, &qd, &qdd, law.columns(), &mut yb);
            let tb: Vector4<f64> = (0..n).map(|j| yb.column(j) * law.estimate()[j]).sum();
            assert!((tb - y * pi).amax() < 1e-9, "{tb} vs {}", y * pi);
        }
        let (lo, hi) = law.bounds();
        for j in 0..n {
            assert!(lo[j] <= law.estimate()[j] && law.estimate()[j] <= hi[j]);
        }
        let names = law.state_names();
        assert!(
            names.iter().any(|(s, _)| s.contains("ee_payload_mass")),
            "{names:?}"
        );
    }
}
