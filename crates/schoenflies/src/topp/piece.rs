//! The time-optimal timing of one rest-to-rest piece of a sampled path ([`PathTable`]) in one
//! call: the grid, its local refinement where the timing switches between torque bounds, the
//! path dynamics along it and the TOPP-RA solves.
//!
//! Between grid points TOPP-RA's timing follows a constant-acceleration arc, so where the
//! timing switches from one torque bound to another (accelerating / braking, or riding the
//! velocity limit curve) no joint is at its limit inside the switching interval. The
//! switches are located by solves on a grid [`Refinement::coarse`] times coarser than the
//! final one: every interval where no joint is within [`Refinement::tol`] of its limit at
//! its start, middle or end (with the profile's `s_dot`, `s_ddot` there, exact inverse
//! dynamics with the smooth Coulomb term) is split, with [`Refinement::reach`] neighbours
//! each side, into [`Refinement::factor`] parts, [`Refinement::levels`] times (the path
//! dynamics of the points already evaluated are reused). The final grid is the uniform one
//! plus the refined nodes where they are denser than it, plus the path's junctions.

use nalgebra::Vector4;

use super::path::PathTable;
use super::{time_optimal_passes, PathPoint, Profile, ToppLimits};
use crate::dynamics::{Friction, MassModel};
use crate::error::{At, Error, SingularityKind};
use crate::kinematics::{Mode, Model};
use crate::params::N_LIMBS;

/// Most grid points of one piece, the uniform grid's and the refined one's (each point holds
/// its path dynamics and its interval's middle: about 700 bytes, so 0.7 GB at the limit).
pub const MAX_GRID_POINTS: usize = 1_000_000;
/// Most refinement levels and parts per split interval of a [`Refinement`].
pub const MAX_REFINE_LEVELS: usize = 32;
pub const MAX_REFINE_FACTOR: usize = 1024;

/// How the grid is refined at the switches (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refinement {
    /// The locating solves use a grid this many times coarser than the final one (>= 1).
    pub coarse: usize,
    /// An interval is "off the limit" if every joint is below `1 - tol` of its limit at its
    /// start, middle and end.
    pub tol: f64,
    /// Off-limit intervals are split into this many parts (>= 2).
    pub factor: usize,
    /// Neighbours each side split too.
    pub reach: usize,
    /// Refinement levels (0: the uniform grid and the junctions only).
    pub levels: usize,
    /// Most TOPP-RA passes of a locating solve (1: no tightening between grid points).
    pub coarse_passes: usize,
}

impl Default for Refinement {
    fn default() -> Self {
        Refinement {
            coarse: 4,
            tol: 4e-3,
            factor: 8,
            reach: 1,
            levels: 3,
            coarse_passes: 3,
        }
    }
}

/// Where on the path a piece failed: arc length `s` [m] and time of the given trajectory
/// `time` [s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPlace {
    pub s: f64,
    pub time: f64,
}

/// An error of [`time_optimal_piece`], with the place on the path where it arose (if any).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceError {
    pub error: Error,
    pub place: Option<PathPlace>,
}

impl From<Error> for PieceError {
    fn from(error: Error) -> Self {
        PieceError { error, place: None }
    }
}

impl std::fmt::Display for PieceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.error)?;
        if let Some(p) = &self.place {
            write!(
                f,
                " (s = {:.6} m, t = {:.6} s of the given path)",
                p.s, p.time
            )?;
        }
        Ok(())
    }
}

impl std::error::Error for PieceError {}

/// The dynamics a piece is timed with.
#[derive(Clone, Copy, Debug)]
pub struct PieceModel<'a> {
    pub model: &'a Model,
    pub mass: &'a MassModel,
    pub friction: &'a Friction,
    pub mode: Mode,
}

/// The timing of one piece.
#[derive(Clone, Debug)]
pub struct PieceTiming {
    /// The TOPP-RA profile on the final grid (`profile.s`, from 0 to the piece's length).
    pub profile: Profile,
    /// The path dynamics at the final grid points.
    pub points: Vec<PathPoint>,
    /// Arc length of the interval middles [m].
    pub s_mid: Vec<f64>,
    /// Time of the given trajectory [s] at the grid points and middles, interleaved
    /// (`2 N - 1`: grid point, middle, grid point, ...).
    pub t_source: Vec<f64>,
    /// Grid points of each locating solve (coarse, then refined).
    pub level_sizes: Vec<usize>,
}

/// A grid with its path dynamics: nodes, middles, and the given trajectory's times there.
struct Grid {
    s: Vec<f64>,
    p: Vec<PathPoint>,
    t: Vec<f64>,
    s_mid: Vec<f64>,
    p_mid: Vec<PathPoint>,
    t_mid: Vec<f64>,
}

/// Evaluates the path dynamics along the table; errors carry the place.
struct Eval<'a> {
    table: &'a PathTable,
    m: PieceModel<'a>,
}

impl Eval<'_> {
    /// `(point, time)` at `sigma`; `row` names the sample in errors.
    fn point(&self, sigma: f64, row: usize) -> Result<(PathPoint, f64), PieceError> {
        let (time, pose, ps, pss) = self.table.at(sigma);
        match self
            .m
            .model
            .path_point(self.m.mass, self.m.friction, &pose, &ps, &pss, self.m.mode)
        {
            Ok(p) => Ok((p, time)),
            Err(e) => Err(PieceError {
                error: e.at_sample(row),
                place: Some(PathPlace { s: sigma, time }),
            }),
        }
    }

    /// The middles of `g.s` (all new).
    fn middles(&self, g: &mut Grid) -> Result<(), PieceError> {
        let n = g.s.len();
        g.s_mid.clear();
        g.p_mid.clear();
        g.t_mid.clear();
        for i in 0..n - 1 {
            let sm = 0.5 * (g.s[i] + g.s[i + 1]);
            let (p, t) = match self.point(sm, 2 * i + 1) {
                Ok(v) => v,
                // A singularity crossed before this middle comes first along the path.
                Err(e) => {
                    let seq = (0..2 * i + 1).map(|k| {
                        if k % 2 == 1 {
                            (g.s_mid[k / 2], g.p_mid[k / 2])
                        } else {
                            (g.s[k / 2], g.p[k / 2])
                        }
                    });
                    return Err(self.first_crossing(seq).unwrap_or(e));
                }
            };
            g.s_mid.push(sm);
            g.p_mid.push(p);
            g.t_mid.push(t);
        }
        Ok(())
    }

    fn solve(
        &self,
        g: &Grid,
        limits: &ToppLimits,
        passes: usize,
        times: bool,
    ) -> Result<Profile, PieceError> {
        time_optimal_passes(&g.s, &g.p, &g.p_mid, limits, 0.0, 0.0, passes, times).map_err(|e| {
            let place = e.sample().filter(|&k| k < g.s.len()).map(|k| PathPlace {
                s: g.s[k],
                time: g.t[k],
            });
            PieceError { error: e, place }
        })
    }
}

/// Does the path cross a singularity between `a` and `b`: the sign of `det J_x` (parallel)
/// or of a `J_theta,ii` (serial) differs? `Some(limb)` (`None` for parallel).
fn crosses(a: &PathPoint, b: &PathPoint) -> Option<Option<usize>> {
    if a.det_jx * b.det_jx < 0.0 {
        return Some(None);
    }
    (0..N_LIMBS)
        .find(|&i| a.jtheta[i] * b.jtheta[i] < 0.0)
        .map(Some)
}

impl Eval<'_> {
    /// The path may pass a singularity between two grid points without any of them being
    /// near it (the thresholds are tight): a sign change of `det J_x` or of a `J_theta,ii`
    /// between neighbouring points (grid points and middles) is located by bisection on `s`
    /// and reported as the singularity it is, with its place.
    fn check_crossings(&self, g: &Grid) -> Result<(), PieceError> {
        let n = g.s.len();
        let seq = (0..2 * n - 1).map(|k| {
            let i = k / 2;
            if k % 2 == 1 {
                (g.s_mid[i], g.p_mid[i])
            } else {
                (g.s[i], g.p[i])
            }
        });
        match self.first_crossing(seq) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The first crossing along `seq` (points in increasing `s`), located.
    fn first_crossing(
        &self,
        mut seq: impl Iterator<Item = (f64, PathPoint)>,
    ) -> Option<PieceError> {
        let mut prev = seq.next()?;
        for (k, cur) in seq.enumerate() {
            if let Some(limb) = crosses(&prev.1, &cur.1) {
                return Some(self.locate_crossing(prev, cur, limb, k));
            }
            prev = cur;
        }
        None
    }

    fn locate_crossing(
        &self,
        a: (f64, PathPoint),
        b: (f64, PathPoint),
        limb: Option<usize>,
        row: usize,
    ) -> PieceError {
        let (mut lo, mut hi) = (a.0, b.0);
        let mut left = a.1;
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if !(mid > lo && mid < hi) {
                break;
            }
            match self.point(mid, row) {
                Err(e) => return e,
                Ok((p, _)) => {
                    if crosses(&left, &p).is_some() {
                        hi = mid;
                    } else {
                        lo = mid;
                        left = p;
                    }
                }
            }
        }
        // The sign changed without the measure passing the threshold (a jump): report it.
        let (time, pose, _, _) = self.table.at(lo);
        let params = &self.m.model.params;
        let (kind, measure, threshold) = match limb {
            None => (
                SingularityKind::Parallel,
                0.0,
                params.singularity.parallel_threshold,
            ),
            Some(_) => (
                SingularityKind::Serial,
                0.0,
                params.singularity.serial_threshold,
            ),
        };
        PieceError {
            error: Error::Singular {
                kind,
                limb,
                measure,
                threshold,
                sample: At(Some(row)),
                pose: [pose[0], pose[1], pose[2], pose[3]],
            },
            place: Some(PathPlace { s: lo, time }),
        }
    }
}

/// Nodes `(s, point)` sorted, without near-duplicates (closer than `1e-6 ds`, the first
/// kept); the last node stays (a node merged into the end is dropped instead).
fn dedup(nodes: &mut Vec<(f64, Option<usize>)>, ds: f64) {
    nodes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let tol = 1e-6 * ds;
    let mut out: Vec<(f64, Option<usize>)> = Vec::with_capacity(nodes.len());
    let n = nodes.len();
    for (k, v) in nodes.iter().enumerate() {
        match out.last() {
            Some(last) if v.0 - last.0 <= tol && k + 1 < n => {}
            _ => out.push(*v),
        }
    }
    let m = out.len();
    if m > 2 && out[m - 1].0 - out[m - 2].0 <= tol {
        out.remove(m - 2);
    }
    *nodes = out;
}

/// Build a grid from `(s, known point index into `from`)` nodes.
fn build(ev: &Eval<'_>, nodes: &[(f64, Option<usize>)], from: &Grid) -> Result<Grid, PieceError> {
    let n = nodes.len();
    let mut g = Grid {
        s: Vec::with_capacity(n),
        p: Vec::with_capacity(n),
        t: Vec::with_capacity(n),
        s_mid: Vec::with_capacity(n),
        p_mid: Vec::with_capacity(n),
        t_mid: Vec::with_capacity(n),
    };
    for (k, &(s, known)) in nodes.iter().enumerate() {
        let (p, t) = match known {
            Some(j) => (from.p[j], from.t[j]),
            None => match ev.point(s, 2 * k) {
                Ok(v) => v,
                // A singularity crossed before the failing point comes first along the path.
                Err(e) => {
                    let seq = g.s.iter().copied().zip(g.p.iter().copied());
                    return Err(ev.first_crossing(seq).unwrap_or(e));
                }
            },
        };
        g.s.push(s);
        g.p.push(p);
        g.t.push(t);
    }
    ev.middles(&mut g)?;
    Ok(g)
}

/// Per interval: no joint within `tol` of its limit at the start, middle and end (exact
/// inverse dynamics with the smooth Coulomb term, the profile's `s_dot`, `s_ddot` there).
/// The first and last intervals (the rests) are never flagged.
fn off_limit(g: &Grid, prof: &Profile, torque: &Vector4<f64>, vs: f64, tol: f64) -> Vec<bool> {
    let n = g.s.len();
    let tau_ratio = |p: &PathPoint, u: f64, y: f64| -> f64 {
        let mut worst = 0.0f64;
        for j in 0..N_LIMBS {
            let coul = if p.f[j] != 0.0 {
                p.f[j] * (p.theta_s[j].abs() * y / vs).tanh()
            } else {
                0.0
            };
            let tau = p.a[j] * u + p.b[j] * y * y + p.c[j] + p.d[j] * y + coul;
            worst = worst.max(tau.abs() / torque[j]);
        }
        worst
    };
    let mut off = vec![false; n - 1];
    for i in 1..n.saturating_sub(2) {
        let (a, b) = (prof.u_start[i], prof.u_end[i]);
        let h = g.s[i + 1] - g.s[i];
        let x_mid = prof.x[i] + a * h + 0.25 * (b - a) * h;
        let y0 = prof.x[i].max(0.0).sqrt();
        let ym = x_mid.max(0.0).sqrt();
        let y1 = prof.x[i + 1].max(0.0).sqrt();
        let worst = tau_ratio(&g.p[i], a, y0)
            .min(tau_ratio(&g.p_mid[i], 0.5 * (a + b), ym))
            .min(tau_ratio(&g.p[i + 1], b, y1));
        off[i] = worst < 1.0 - tol;
    }
    off
}

/// The time-optimal timing of the piece `table` (rest to rest) within `limits`: a uniform
/// grid of `grid` points (>= 2) refined at the switches (`refine`), the path's `junctions`
/// (times of the given trajectory [s]; kinks of the path dynamics) as grid points (unless
/// there are more than `grid / refine.coarse` of them). The smooth Coulomb term of the
/// off-limit checks uses the friction's `velocity_scale`.
///
/// Errors: path dynamics errors ([`Error::Unreachable`], [`Error::Singular`], ...) and
/// [`Error::PathInfeasible`] with the place on the path, [`Error::Parameter`] for bad limits
/// or options.
pub fn time_optimal_piece(
    table: &PathTable,
    m: PieceModel<'_>,
    junctions: &[f64],
    limits: &ToppLimits,
    grid: usize,
    refine: &Refinement,
) -> Result<PieceTiming, PieceError> {
    limits.validate()?;
    if grid < 2 || refine.coarse < 1 || refine.factor < 2 || !(refine.tol >= 0.0) {
        return Err(Error::Parameter {
            key: "grid",
            limb: None,
            value: grid as f64,
            reason: "the grid needs at least 2 points, coarse >= 1, factor >= 2, tol >= 0",
        }
        .into());
    }
    for (key, value, max, reason) in [
        (
            "grid",
            grid,
            MAX_GRID_POINTS,
            "more than 1000000 grid points (about 700 bytes each)",
        ),
        (
            "refine.levels",
            refine.levels,
            MAX_REFINE_LEVELS,
            "more than 32 refinement levels",
        ),
        (
            "refine.factor",
            refine.factor,
            MAX_REFINE_FACTOR,
            "more than 1024 parts per split interval",
        ),
    ] {
        if value > max {
            return Err(Error::Parameter {
                key,
                limb: None,
                value: value as f64,
                reason,
            }
            .into());
        }
    }
    let vs = m.friction.velocity_scale;
    let ev = Eval { table, m };
    let length = table.length();
    let ds = length / (grid - 1) as f64;
    let (t0, t1) = table.span();
    let mut joints: Vec<f64> = junctions
        .iter()
        .filter(|&&tj| tj > t0 && tj < t1)
        .map(|&tj| table.sigma_of(tj))
        .filter(|&s| s > 1e-3 * ds && s < length - 1e-3 * ds)
        .collect();
    if joints.len() > grid / refine.coarse {
        joints.clear();
    }
    let linspace = |n: usize| (0..n).map(move |k| length * k as f64 / (n - 1) as f64);
    let empty = Grid {
        s: Vec::new(),
        p: Vec::new(),
        t: Vec::new(),
        s_mid: Vec::new(),
        p_mid: Vec::new(),
        t_mid: Vec::new(),
    };
    let mut nodes: Vec<(f64, Option<usize>)> = linspace((grid / refine.coarse).max(10))
        .chain(joints.iter().copied())
        .map(|s| (s, None))
        .collect();
    dedup(&mut nodes, ds);
    let mut g = build(&ev, &nodes, &empty)?;
    ev.check_crossings(&g)?;
    let mut level_sizes = Vec::with_capacity(refine.levels);
    for _ in 0..refine.levels {
        level_sizes.push(g.s.len());
        let prof = ev.solve(&g, limits, refine.coarse_passes, false)?;
        let off = off_limit(&g, &prof, &limits.torque, vs, refine.tol);
        if !off.iter().any(|&o| o) {
            break;
        }
        let n = g.s.len();
        let mut mark = off.clone();
        for r in 1..=refine.reach {
            for i in 0..n - 1 {
                if off[i] {
                    if i >= r {
                        mark[i - r] = true;
                    }
                    if i + r < n - 1 {
                        mark[i + r] = true;
                    }
                }
            }
        }
        // The refined grid's size before it is built: bounded like the uniform grid.
        let marked = mark[..n - 1].iter().filter(|&&m| m).count();
        let size = n + marked * (refine.factor - 1);
        if size > MAX_GRID_POINTS {
            return Err(Error::Parameter {
                key: "refine",
                limb: None,
                value: size as f64,
                reason: "the refined grid would have more than 1000000 points (about 700 bytes \
                         each): fewer levels, a smaller factor or a coarser grid",
            }
            .into());
        }
        // Split the marked intervals; the nodes and middles already evaluated are kept.
        let mut next = Grid {
            s: Vec::with_capacity(2 * n),
            p: Vec::with_capacity(2 * n),
            t: Vec::with_capacity(2 * n),
            s_mid: Vec::new(),
            p_mid: Vec::new(),
            t_mid: Vec::new(),
        };
        for i in 0..n {
            next.s.push(g.s[i]);
            next.p.push(g.p[i]);
            next.t.push(g.t[i]);
            if i + 1 == n || !mark[i] {
                continue;
            }
            let h = g.s[i + 1] - g.s[i];
            for k in 1..refine.factor {
                if 2 * k == refine.factor {
                    next.s.push(g.s_mid[i]);
                    next.p.push(g.p_mid[i]);
                    next.t.push(g.t_mid[i]);
                    continue;
                }
                let s = g.s[i] + h * k as f64 / refine.factor as f64;
                let (p, t) = ev.point(s, 2 * next.s.len())?;
                next.s.push(s);
                next.p.push(p);
                next.t.push(t);
            }
        }
        // Middles: those of unsplit intervals are the old ones.
        let mut j = 0;
        for i in 0..next.s.len() - 1 {
            while g.s[j + 1] <= next.s[i] {
                j += 1;
            }
            if next.s[i] == g.s[j] && next.s[i + 1] == g.s[j + 1] {
                next.s_mid.push(g.s_mid[j]);
                next.p_mid.push(g.p_mid[j]);
                next.t_mid.push(g.t_mid[j]);
            } else {
                let sm = 0.5 * (next.s[i] + next.s[i + 1]);
                let (p, t) = ev.point(sm, 2 * i + 1)?;
                next.s_mid.push(sm);
                next.p_mid.push(p);
                next.t_mid.push(t);
            }
        }
        g = next;
    }
    // The final grid: uniform, plus the refined nodes where they are denser than it.
    let n = g.s.len();
    let mut nodes: Vec<(f64, Option<usize>)> = linspace(grid).map(|s| (s, None)).collect();
    for k in 0..n {
        let left = if k > 0 {
            g.s[k] - g.s[k - 1]
        } else {
            f64::INFINITY
        };
        let right = if k + 1 < n {
            g.s[k + 1] - g.s[k]
        } else {
            f64::INFINITY
        };
        if left.min(right) < 0.75 * ds {
            nodes.push((g.s[k], Some(k)));
        }
    }
    nodes.extend(joints.iter().map(|&s| (s, None)));
    dedup(&mut nodes, ds);
    let fin = build(&ev, &nodes, &g)?;
    ev.check_crossings(&fin)?;
    let profile = ev.solve(&fin, limits, super::MAX_PASSES, true)?;
    let mut t_source = Vec::with_capacity(2 * fin.s.len() - 1);
    for i in 0..fin.s.len() {
        t_source.push(fin.t[i]);
        if i + 1 < fin.s.len() {
            t_source.push(fin.t_mid[i]);
        }
    }
    Ok(PieceTiming {
        profile,
        points: fin.p,
        s_mid: fin.s_mid,
        t_source,
        level_sizes,
    })
}

/// [`time_optimal_piece`] of every piece `(table, junctions)` of a path, the pieces timed in
/// parallel on up to `threads` threads (they are independent: each starts and ends at rest).
/// One result per piece, in order.
pub fn time_optimal_pieces(
    pieces: &[(&PathTable, &[f64])],
    m: PieceModel<'_>,
    limits: &ToppLimits,
    grid: usize,
    refine: &Refinement,
    threads: usize,
) -> Vec<Result<PieceTiming, PieceError>> {
    let solve = |&(table, junctions): &(&PathTable, &[f64])| {
        time_optimal_piece(table, m, junctions, limits, grid, refine)
    };
    let threads = threads.clamp(1, pieces.len().max(1));
    if threads == 1 {
        return pieces.iter().map(solve).collect();
    }
    // Piece k on thread k % threads; the calling thread takes its share too.
    let mut out: Vec<Option<Result<PieceTiming, PieceError>>> = vec![None; pieces.len()];
    std::thread::scope(|scope| {
        let handles: Vec<_> = (1..threads)
            .map(|w| {
                scope.spawn(move || {
                    (w..pieces.len())
                        .step_by(threads)
                        .map(|k| (k, solve(&pieces[k])))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for k in (0..pieces.len()).step_by(threads) {
            out[k] = Some(solve(&pieces[k]));
        }
        for h in handles {
            // A panic in a worker is a bug: propagate it rather than return a partial result.
            for (k, r) in h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)) {
                out[k] = Some(r);
            }
        }
    });
    out.into_iter()
        .map(|r| r.expect("every piece is timed by one thread"))
        .collect()
}
