//! Proof of real-time safety: a counting global allocator sees 0 allocations and 0 frees over
//! 10^6 `sf_controller_step` calls after construction, for each law; the error path (NaN input,
//! unreachable reference) and the simulated plant's step do not allocate either.
//!
//! Counting is per thread (a `const` thread-local flag), so the test harness's own threads do
//! not disturb the count. Run with `--release` (10^6 steps per law).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ptr;
use std::sync::atomic::{AtomicU64, Ordering};

use common::*;
use schoenflies_c::*;

struct Counting;

static ALLOCS: AtomicU64 = AtomicU64::new(0);
static FREES: AtomicU64 = AtomicU64::new(0);

thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ON.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        if ON.with(|c| c.get()) {
            FREES.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.dealloc(p, layout) }
    }
    unsafe fn realloc(&self, p: *mut u8, layout: Layout, new: usize) -> *mut u8 {
        if ON.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
            FREES.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(p, layout, new) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// (allocations, frees) made by `f` on this thread.
fn count(f: impl FnOnce()) -> (u64, u64) {
    let (a0, f0) = (
        ALLOCS.load(Ordering::Relaxed),
        FREES.load(Ordering::Relaxed),
    );
    ON.with(|c| c.set(true));
    f();
    ON.with(|c| c.set(false));
    (
        ALLOCS.load(Ordering::Relaxed) - a0,
        FREES.load(Ordering::Relaxed) - f0,
    )
}

const STEPS: usize = 1_000_000;
const PERIOD: f64 = 1.0 / 4000.0;

#[test]
fn the_control_step_does_not_allocate() {
    // The counter itself works: a Vec is seen.
    let (a, f) = count(|| drop(std::hint::black_box(vec![1u8; 16])));
    assert_eq!((a, f), (1, 1));

    let robot = robot();
    let h = home(unsafe { &*robot });
    for law in LAWS {
        let ctl = controller(robot, spec_of(law)).unwrap();
        // Precompute nothing: the reference, its joint image and a measured state off the
        // reference are made inside the counted loop through the ABI too.
        let mut bad = 0usize;
        let mut tau_sum = 0.0;
        let (a, f) = count(|| {
            let (mut th, mut thd, mut thdd) = ([0.0; 4], [0.0; 4], [0.0; 4]);
            let mut tau = [0.0; 4];
            for k in 0..STEPS {
                let t = k as f64 * PERIOD;
                let [p, pd, pdd] = reference(&h, t);
                let s = unsafe {
                    sf_joint_reference(
                        robot,
                        p.as_ptr(),
                        pd.as_ptr(),
                        pdd.as_ptr(),
                        th.as_mut_ptr(),
                        thd.as_mut_ptr(),
                        thdd.as_mut_ptr(),
                    )
                };
                // A tracking error of a few mrad that changes every step (the forward geometry
                // has to iterate).
                let e = 2e-3 * (0.37 * k as f64).sin();
                let theta = [th[0] + e, th[1] - e, th[2] + 0.5 * e, th[3] - 0.5 * e];
                let theta_dot = [thd[0] + 10.0 * e, thd[1], thd[2] - 10.0 * e, thd[3]];
                let s2 = unsafe {
                    sf_controller_step(
                        ctl,
                        t,
                        theta.as_ptr(),
                        theta_dot.as_ptr(),
                        p.as_ptr(),
                        pd.as_ptr(),
                        pdd.as_ptr(),
                        tau.as_mut_ptr(),
                    )
                };
                if s != SfStatus::SfOk || s2 != SfStatus::SfOk {
                    bad += 1;
                }
                tau_sum += tau[0].abs();
            }
        });
        assert_eq!(bad, 0, "{law}: {}", last_error());
        assert!(
            tau_sum > 0.0 && tau_sum.is_finite(),
            "{law}: the loop ran ({tau_sum})"
        );
        assert_eq!(
            (a, f),
            (0, 0),
            "{law}: allocations / frees in {STEPS} sf_controller_step calls"
        );

        // The error path records its message without allocating either.
        let (a, f) = count(|| {
            let nan = [f64::NAN, 0.0, 0.0, 0.0];
            let far = [h[0] + 5.0, h[1], h[2], h[3]];
            let z = [0.0; 4];
            let mut tau = [0.0; 4];
            for k in 0..10_000 {
                let t = 1e3 + k as f64;
                let s = unsafe {
                    sf_controller_step(
                        ctl,
                        t,
                        nan.as_ptr(),
                        z.as_ptr(),
                        h.as_ptr(),
                        z.as_ptr(),
                        z.as_ptr(),
                        tau.as_mut_ptr(),
                    )
                };
                assert_eq!(s, SfStatus::SfErrNonFinite);
                let s = unsafe {
                    sf_controller_step(
                        ctl,
                        t,
                        z.as_ptr(),
                        z.as_ptr(),
                        far.as_ptr(),
                        z.as_ptr(),
                        z.as_ptr(),
                        tau.as_mut_ptr(),
                    )
                };
                assert_eq!(s, SfStatus::SfErrUnreachable);
                let s = unsafe {
                    sf_controller_step(
                        ctl,
                        t,
                        ptr::null(),
                        z.as_ptr(),
                        h.as_ptr(),
                        z.as_ptr(),
                        z.as_ptr(),
                        tau.as_mut_ptr(),
                    )
                };
                assert_eq!(s, SfStatus::SfErrNullPointer);
            }
        });
        assert_eq!(
            (a, f),
            (0, 0),
            "{law}: allocations / frees on the error path"
        );
        assert!(last_error().contains("`theta` is NULL"), "{}", last_error());
        let (a, f) = count(|| assert_eq!(unsafe { sf_controller_reset(ctl) }, SfStatus::SfOk));
        assert_eq!((a, f), (0, 0), "{law}: reset");
        unsafe { sf_controller_free(ctl) };
    }

    // The simulated plant's step and state read do not allocate (a closed loop holding the
    // reference with computed torque for 2.5 s).
    let ctl = controller(robot, spec_of("computed_torque")).unwrap();
    let mut plant = ptr::null_mut();
    let [p0, v0, _] = reference(&h, 0.0);
    let spec = c"model = \"rigid\"\nsubsteps = 2";
    assert_eq!(
        unsafe { sf_plant_new(robot, spec.as_ptr(), p0.as_ptr(), v0.as_ptr(), &mut plant) },
        SfStatus::SfOk
    );
    let (a, f) = count(|| {
        let (mut p, mut pd, mut th, mut thd, mut tau) =
            ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
        for k in 0..10_000 {
            let t = k as f64 * PERIOD;
            let [r, rd, rdd] = reference(&h, t);
            assert_eq!(
                unsafe {
                    sf_plant_state(
                        plant,
                        p.as_mut_ptr(),
                        pd.as_mut_ptr(),
                        th.as_mut_ptr(),
                        thd.as_mut_ptr(),
                    )
                },
                SfStatus::SfOk
            );
            let s = unsafe {
                sf_controller_step(
                    ctl,
                    t,
                    th.as_ptr(),
                    thd.as_ptr(),
                    r.as_ptr(),
                    rd.as_ptr(),
                    rdd.as_ptr(),
                    tau.as_mut_ptr(),
                )
            };
            assert_eq!(s, SfStatus::SfOk);
            assert_eq!(
                unsafe { sf_plant_step(plant, tau.as_ptr(), PERIOD) },
                SfStatus::SfOk
            );
        }
        assert!(
            (p[0] - h[0]).abs() < 0.1,
            "the loop tracked the reference: {p:?}"
        );
    });
    assert_eq!((a, f), (0, 0), "sf_plant_step");
    unsafe {
        sf_controller_free(ctl);
        sf_plant_free(plant);
        sf_robot_free(robot);
    }
}
