//! The payload as a function of the cycle: picked at one instant, released at another, repeated
//! every period (`docs/payload.md`).
//!
//! A [`PayloadSchedule`] is piecewise constant and periodic: breakpoints `(t_k, m_k)` with
//! `0 <= t_0 < t_1 < ... < period`; from `t_k` to `t_{k+1}` the end effector carries `m_k` [kg],
//! and after the last breakpoint `m_last` holds until `t_0` of the next period (so before `t_0`
//! in the first period too). [`PayloadSchedule::pick_and_place`] is the gripper's schedule:
//! `mass` from the pick instant to the place instant, nothing from there to the next pick.
//!
//! The mass jumps; the state of the robot does not (the part is at rest relative to the
//! gripper when it is gripped or released). The dynamics are linear in the payload, so a
//! scheduled plant or controller model is the model at the schedule's mass
//! ([`MassModel::with_payload_change`](crate::MassModel::with_payload_change)). Fixed capacity,
//! `Copy`: nothing allocates.
//!
//! A scheduled plant or controller model holds one mass model per breakpoint
//! ([`ScheduledMass`], built once): the model at breakpoint `k` is the robot's with
//! `inertia.payload = m_k` and the part's inertia about z scaled with its mass,
//! `inertia.payload_inertia = m_k I_p / m_p` from the robot's own `I_p / m_p` (0 when the robot
//! file's payload is 0; the lumped model has no yaw inertia at all) ([`scheduled_params`]).
//! A constant schedule at the robot's payload is therefore that robot's model bit for bit.
//!
//! **When a jump takes effect.** The mass is held over each integrator step: a step (an RK4
//! substep of the plant, a control period of the controller's model) carries the mass in force
//! at its start, so a jump takes effect at the first step boundary at or after its instant
//! ([`ScheduledMass::at`]; a breakpoint within [`ON_BOUNDARY`] of a step after a boundary counts
//! as on it, against rounding of `t0 + k T`). The cycle's pick and place instants are on the
//! control grid, where this is exact; splitting steps would cost every step a branch and an
//! uneven RK4 step, for instants that are almost never off the grid.

use crate::dynamics::{MassModel, MassModelKind};
use crate::error::{Error, Result};
use crate::kinematics::Model;
use crate::params::RobotParams;

/// How far after a step boundary (as a share of the step) a breakpoint still counts as on the
/// boundary: the sample times `t0 + k T` are rounded, the schedule's instants too.
pub const ON_BOUNDARY: f64 = 1e-6;

/// Most breakpoints a schedule may have.
pub const MAX_BREAKPOINTS: usize = 16;

/// Largest payload [kg] a schedule accepts (the schema's `inertia.payload` range).
pub const MAX_PAYLOAD: f64 = 1000.0;

/// The end effector's payload [kg] over one period, repeated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PayloadSchedule {
    period: f64,
    len: usize,
    times: [f64; MAX_BREAKPOINTS],
    masses: [f64; MAX_BREAKPOINTS],
}

const KEY: &str = "payload_schedule";

impl PayloadSchedule {
    /// A schedule from breakpoints `(t [s], mass [kg])` over one period `period` [s]:
    /// `Error::Parameter`/`Invalid` (key `payload_schedule`) for a period that is not positive
    /// and finite, no breakpoint or more than [`MAX_BREAKPOINTS`], a time outside
    /// `[0, period)` (a schedule not over one period), times not strictly increasing, or a mass
    /// that is negative, not finite or above [`MAX_PAYLOAD`].
    pub fn new(period: f64, points: &[(f64, f64)]) -> Result<PayloadSchedule> {
        if !(period.is_finite() && period > 0.0) {
            return Err(Error::Parameter {
                key: "payload_schedule.period",
                limb: None,
                value: period,
                reason: "the schedule's period must be positive and finite [s]",
            });
        }
        if points.is_empty() || points.len() > MAX_BREAKPOINTS {
            return Err(Error::Parameter {
                key: KEY,
                limb: None,
                value: points.len() as f64,
                reason: "a schedule has 1 to 16 breakpoints (t [s], mass [kg])",
            });
        }
        let mut s = PayloadSchedule {
            period,
            len: points.len(),
            times: [0.0; MAX_BREAKPOINTS],
            masses: [0.0; MAX_BREAKPOINTS],
        };
        for (k, &(t, m)) in points.iter().enumerate() {
            if !(t.is_finite() && (0.0..period).contains(&t)) {
                return Err(Error::Parameter {
                    key: "payload_schedule.time",
                    limb: None,
                    value: t,
                    reason: "a breakpoint's time must lie in [0, period) s: the schedule is \
                             one period, repeated",
                });
            }
            if k > 0 && t <= s.times[k - 1] {
                return Err(Error::Parameter {
                    key: "payload_schedule.time",
                    limb: None,
                    value: t,
                    reason: "breakpoint times must be strictly increasing (out of order or \
                             repeated)",
                });
            }
            if !(m.is_finite() && (0.0..=MAX_PAYLOAD).contains(&m)) {
                return Err(Error::Parameter {
                    key: "payload_schedule.mass",
                    limb: None,
                    value: m,
                    reason: "a scheduled payload must be finite, >= 0 and <= 1000 kg",
                });
            }
            s.times[k] = t;
            s.masses[k] = m;
        }
        Ok(s)
    }

    /// The same payload `mass` [kg] all the time (period `period` [s]).
    pub fn constant(period: f64, mass: f64) -> Result<PayloadSchedule> {
        PayloadSchedule::new(period, &[(0.0, mass)])
    }

    /// The gripper's schedule: `mass` [kg] from the pick instant `pick` [s] to the place
    /// instant `place` [s] (both in `[0, period)`, in either order: a pick after the place
    /// carries the part across the period's end), nothing otherwise.
    pub fn pick_and_place(
        period: f64,
        pick: f64,
        place: f64,
        mass: f64,
    ) -> Result<PayloadSchedule> {
        if pick == place {
            return Err(Error::Parameter {
                key: "payload_schedule.place",
                limb: None,
                value: place,
                reason: "the place instant must differ from the pick instant [s]",
            });
        }
        if pick < place {
            PayloadSchedule::new(period, &[(pick, mass), (place, 0.0)])
        } else {
            PayloadSchedule::new(period, &[(place, 0.0), (pick, mass)])
        }
    }

    /// The period [s].
    pub fn period(&self) -> f64 {
        self.period
    }

    /// The breakpoints `(t [s], mass [kg])`, in order.
    pub fn breakpoints(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        (0..self.len).map(|k| (self.times[k], self.masses[k]))
    }

    /// The payload [kg] at time `t` [s] (any `t`: the schedule repeats; `t` is taken modulo
    /// the period).
    #[inline]
    pub fn mass_at(&self, t: f64) -> f64 {
        self.masses[self.index_at(t)]
    }

    /// The breakpoint in force at time `t` [s] (`t` modulo the period; before the first
    /// breakpoint, the last one's of the previous period).
    #[inline]
    pub fn index_at(&self, t: f64) -> usize {
        let tau = t.rem_euclid(self.period);
        let mut k = self.len - 1;
        for j in 0..self.len {
            if self.times[j] <= tau {
                k = j;
            } else {
                break;
            }
        }
        k
    }

    /// The number of breakpoints (1 to [`MAX_BREAKPOINTS`]).
    #[allow(clippy::len_without_is_empty)]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True if every breakpoint carries the same mass (the payload never jumps).
    pub fn is_constant(&self) -> bool {
        self.masses[..self.len].iter().all(|&m| m == self.masses[0])
    }

    /// True while the gripper holds a part (a payload above zero) at time `t` [s].
    #[inline]
    pub fn holding(&self, t: f64) -> bool {
        self.mass_at(t) > 0.0
    }

    /// The largest scheduled payload [kg].
    pub fn max_mass(&self) -> f64 {
        self.masses[..self.len].iter().fold(0.0, |a, &m| a.max(m))
    }

    /// The time-average payload [kg] over one period.
    pub fn mean_mass(&self) -> f64 {
        let mut sum = 0.0;
        for k in 0..self.len {
            let end = if k + 1 < self.len {
                self.times[k + 1]
            } else {
                self.times[0] + self.period
            };
            sum += self.masses[k] * (end - self.times[k]);
        }
        sum / self.period
    }

    /// The same schedule with every mass scaled by `factor` (>= 0).
    pub fn scaled(&self, factor: f64) -> Result<PayloadSchedule> {
        let mut pts = [(0.0, 0.0); MAX_BREAKPOINTS];
        for (k, (t, m)) in self.breakpoints().enumerate() {
            pts[k] = (t, m * factor);
        }
        PayloadSchedule::new(self.period, &pts[..self.len])
    }
}

/// `params` with the payload `mass` [kg] of a schedule: `mass.payload = mass` and the part's
/// inertia about z scaled with it, `payload_inertia = I_p (mass / m_p)` from the robot's own
/// `payload_inertia` `I_p` and `payload` `m_p` (0 if `m_p = 0`). At `mass = m_p` these are the
/// robot's own values exactly. (A fixed payload given as a number, `plant_payload = 2.0`,
/// replaces the mass only and keeps the robot's `payload_inertia`: the interfaces' meaning of a
/// number, unchanged.)
pub fn scheduled_params(params: &RobotParams, mass: f64) -> RobotParams {
    let mut p = *params;
    let (m0, i0) = (params.mass.payload, params.mass.payload_inertia);
    p.mass.payload = mass;
    p.mass.payload_inertia = if m0 > 0.0 { i0 * (mass / m0) } else { 0.0 };
    p
}

/// A mass model per breakpoint of a [`PayloadSchedule`], built once: what a scheduled plant or
/// controller model reads at every step (no allocation, no rebuild in the loop). `Copy`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScheduledMass {
    schedule: PayloadSchedule,
    models: [MassModel; MAX_BREAKPOINTS],
}

impl ScheduledMass {
    /// The models `build(m_k)` of every breakpoint mass `m_k` [kg] of `schedule` (the first
    /// error of `build` is returned).
    pub fn new(
        schedule: PayloadSchedule,
        mut build: impl FnMut(f64) -> Result<MassModel>,
    ) -> Result<ScheduledMass> {
        let first = build(schedule.masses[0])?;
        let mut models = [first; MAX_BREAKPOINTS];
        for k in 1..schedule.len {
            models[k] = build(schedule.masses[k])?;
        }
        Ok(ScheduledMass { schedule, models })
    }

    /// The mass model `kind` of `model`'s robot at every breakpoint, with the payload and its
    /// inertia of [`scheduled_params`].
    pub fn of_robot(
        model: &Model,
        kind: MassModelKind,
        schedule: PayloadSchedule,
    ) -> ScheduledMass {
        ScheduledMass::new(schedule, |m| {
            let mut loaded = *model;
            loaded.params = scheduled_params(&model.params, m);
            Ok(kind.build(&loaded))
        })
        .expect("building a mass model does not fail")
    }

    /// The schedule.
    pub fn schedule(&self) -> &PayloadSchedule {
        &self.schedule
    }

    /// The mass models, one per breakpoint, in order.
    pub fn models(&self) -> &[MassModel] {
        &self.models[..self.schedule.len]
    }

    /// The mass model held over a step of length `step` [s] (>= 0) that starts at `t` [s]: the
    /// breakpoint in force at `t + ON_BOUNDARY * step` (see the module docs).
    #[inline]
    pub fn at(&self, t: f64, step: f64) -> &MassModel {
        &self.models[self.schedule.index_at(t + ON_BOUNDARY * step)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pick_and_place_schedule_holds_the_part_between_pick_and_place_and_repeats() {
        let s = PayloadSchedule::pick_and_place(0.5, 0.0, 0.25, 1.2).unwrap();
        for (t, m) in [
            (0.0, 1.2),
            (0.1, 1.2),
            (0.2499, 1.2),
            (0.25, 0.0),
            (0.49, 0.0),
            (0.5, 1.2),
            (0.76, 0.0),
            (-0.1, 0.0),
        ] {
            assert_eq!(s.mass_at(t), m, "t = {t}");
        }
        assert!((s.mean_mass() - 0.6).abs() < 1e-15);
        // Picked late in the period: carried across the period's end.
        let w = PayloadSchedule::pick_and_place(1.0, 0.8, 0.3, 2.0).unwrap();
        assert_eq!(w.mass_at(0.1), 2.0);
        assert_eq!(w.mass_at(0.5), 0.0);
        assert_eq!(w.mass_at(0.9), 2.0);
        assert!((w.mean_mass() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn bad_schedules_are_refused_naming_what_is_wrong() {
        let key = |e: Error| match e {
            Error::Parameter { key, .. } => key,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            key(PayloadSchedule::new(0.0, &[(0.0, 1.0)]).unwrap_err()),
            "payload_schedule.period"
        );
        assert_eq!(
            key(PayloadSchedule::new(1.0, &[]).unwrap_err()),
            "payload_schedule"
        );
        assert_eq!(
            key(PayloadSchedule::new(1.0, &[(1.0, 1.0)]).unwrap_err()),
            "payload_schedule.time"
        );
        assert_eq!(
            key(PayloadSchedule::new(1.0, &[(0.5, 1.0), (0.2, 0.0)]).unwrap_err()),
            "payload_schedule.time"
        );
        assert_eq!(
            key(PayloadSchedule::new(1.0, &[(0.0, -1.0)]).unwrap_err()),
            "payload_schedule.mass"
        );
        assert_eq!(
            key(PayloadSchedule::new(1.0, &[(0.0, f64::NAN)]).unwrap_err()),
            "payload_schedule.mass"
        );
        assert_eq!(
            key(PayloadSchedule::pick_and_place(1.0, 0.2, 0.2, 1.0).unwrap_err()),
            "payload_schedule.place"
        );
    }
}
