//! Latency of one `sf_controller_step` through the C ABI, per control law: p50, p99, p99.9 and
//! max over 10^6 steps (`SF_BENCH_STEPS` to change), each step timed alone with the monotonic
//! clock, the thread pinned to one CPU where the OS allows (and SCHED_FIFO, mlockall where
//! permitted; the table says what was granted). Inputs are a smooth reference about the home
//! pose with a few mrad of tracking error, made outside the timed region.
//!
//! Every 1000 steps the thread sleeps 1 ms (untimed), as a real loop sleeps between periods.
//!
//! `cargo bench -p schoenflies-c --bench latency` prints a Markdown table (docs/benchmarks.md).

use std::ffi::CString;
use std::hint::black_box;
use std::ptr;
use std::time::Instant;

use schoenflies_c::*;

const LAWS: [(&str, &str); 7] = [
    (
        "computed_torque",
        "law = \"computed_torque\"\nkp = 955.0\nkd = 1000.0\nlam = 0.5",
    ),
    (
        "pid_computed_torque",
        "law = \"pid_computed_torque\"\nkp = 955.0\nkd = 1000.0\nki = 2000.0\nintegral_limit = 0.05\nlam = 0.5",
    ),
    ("pd", "law = \"pd\"\nkp = 60.0\nkd = 3.0"),
    (
        "pd_gravity",
        "law = \"pd_gravity\"\nkp = 60.0\nkd = 3.0\nmodel = \"lumped\"\nfriction = \"params\"",
    ),
    (
        "pd_feedforward",
        "law = \"pd_feedforward\"\nkp = 60.0\nkd = 3.0\nlam = 0.5\nfriction = \"paper\"",
    ),
    (
        "adaptive_computed_torque",
        "law = \"adaptive_computed_torque\"\nkp = 955.0\nkd = 1000.0\nlam = 0.5",
    ),
    (
        "adaptive_computed_torque (base)",
        "law = \"adaptive_computed_torque\"\nadapt = \"base\"\nsigma = 2.0\nlam = 0.5",
    ),
];
const PERIOD: f64 = 1.0 / 4000.0;

fn reference(h: &[f64; 4], t: f64) -> [[f64; 4]; 3] {
    let w = std::f64::consts::TAU;
    let (s1, c1) = (w * t).sin_cos();
    let a = [0.04, 0.03, 0.02, 0.5];
    [
        [
            h[0] + a[0] * s1,
            h[1] + a[1] * c1 - a[1],
            h[2] + a[2] * (1.0 - c1),
            h[3] + a[3] * s1,
        ],
        [a[0] * w * c1, -a[1] * w * s1, a[2] * w * s1, a[3] * w * c1],
        [
            -a[0] * w * w * s1,
            -a[1] * w * w * c1,
            a[2] * w * w * c1,
            -a[3] * w * w * s1,
        ],
    ]
}

/// Pin to the last CPU, ask for SCHED_FIFO and locked memory; say what was granted.
fn realtime_setup() -> String {
    let mut got = Vec::new();
    unsafe {
        let n = libc::sysconf(libc::_SC_NPROCESSORS_ONLN).max(1) as usize;
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(n - 1, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0 {
            got.push(format!("pinned to CPU {}", n - 1));
        } else {
            got.push("not pinned (sched_setaffinity refused)".into());
        }
        let sp = libc::sched_param { sched_priority: 80 };
        if libc::sched_setscheduler(0, libc::SCHED_FIFO, &sp) == 0 {
            got.push("SCHED_FIFO 80".into());
        } else {
            got.push("SCHED_OTHER (SCHED_FIFO not permitted)".into());
        }
        if libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) == 0 {
            got.push("memory locked".into());
        } else {
            got.push("memory not locked (mlockall refused)".into());
        }
    }
    got.join(", ")
}

fn pct(sorted: &[u64], p: f64) -> f64 {
    let i = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[i] as f64 / 1e3
}

fn main() {
    let steps: usize = std::env::var("SF_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let setup = realtime_setup();
    let mut robot = ptr::null_mut();
    assert_eq!(unsafe { sf_robot_prototype(&mut robot) }, SfStatus::SfOk);
    let mut h = [0.0; 4];
    unsafe { sf_robot_home(robot, h.as_mut_ptr()) };

    // The clock's own cost: two back-to-back reads.
    let mut clock = Vec::with_capacity(100_000);
    for _ in 0..100_000 {
        let a = Instant::now();
        clock.push(black_box(Instant::now()).duration_since(a).as_nanos() as u64);
    }
    clock.sort_unstable();

    println!(
        "{steps} steps per law; {setup}; timer overhead p50 {:.3} us (not subtracted)\n",
        pct(&clock, 50.0)
    );
    println!("| law | p50 [us] | p99 [us] | p99.9 [us] | max [us] | mean [us] | share of the 250 us period at p99.9 |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let mut ns = vec![0u64; steps];
    for (law, spec) in LAWS {
        let spec = CString::new(spec).unwrap();
        let mut ctl = ptr::null_mut();
        assert_eq!(
            unsafe { sf_controller_new(robot, spec.as_ptr(), &mut ctl) },
            SfStatus::SfOk
        );
        let (mut th, mut thd, mut thdd, mut tau) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
        let mut run = |k: usize, timed: bool| -> u64 {
            let t = k as f64 * PERIOD;
            let [p, pd, pdd] = reference(&h, t);
            unsafe {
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
            let e = 2e-3 * (0.37 * k as f64).sin();
            let theta = [th[0] + e, th[1] - e, th[2] + 0.5 * e, th[3] - 0.5 * e];
            let theta_dot = [thd[0] + 10.0 * e, thd[1], thd[2] - 10.0 * e, thd[3]];
            let start = Instant::now();
            let s = unsafe {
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
            let d = start.elapsed().as_nanos() as u64;
            assert_eq!(s, SfStatus::SfOk);
            black_box(&tau);
            if timed {
                d
            } else {
                0
            }
        };
        for k in 0..10_000 {
            run(k, false);
        }
        unsafe { sf_controller_reset(ctl) };
        for (k, slot) in ns.iter_mut().enumerate() {
            *slot = run(k, true);
            if k % 1000 == 999 {
                // A real loop sleeps between periods; without a pause a SCHED_FIFO thread that
                // never sleeps is stopped by the kernel's RT throttling (50 ms per second by
                // default), which would show up as the max.
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
        let mean = ns.iter().sum::<u64>() as f64 / steps as f64 / 1e3;
        ns.sort_unstable();
        let p999 = pct(&ns, 99.9);
        println!(
            "| {law} | {:.2} | {:.2} | {:.2} | {:.1} | {:.2} | {:.1} % |",
            pct(&ns, 50.0),
            pct(&ns, 99.0),
            p999,
            *ns.last().unwrap() as f64 / 1e3,
            mean,
            100.0 * p999 / 250.0
        );
        unsafe { sf_controller_free(ctl) };
    }

    // The same computed-torque step called in Rust, without the C boundary (handle checks,
    // catch_unwind, array copies): what the ABI adds.
    let model = schoenflies::Model::new(schoenflies::RobotParams::prototype()).unwrap();
    let spec = schoenflies_c::spec::controller_spec(LAWS[0].1).unwrap();
    let mut step = schoenflies_c::adapter::ControlStep::new(&model, &spec).unwrap();
    for (k, slot) in ns.iter_mut().enumerate() {
        let t = k as f64 * PERIOD;
        let [p, pd, pdd] = reference(&h, t);
        let [th, thd, _] = model
            .joint_reference(&p.into(), &pd.into(), &pdd.into(), model.params.mode)
            .unwrap();
        let e = 2e-3 * (0.37 * k as f64).sin();
        let theta = nalgebra::Vector4::new(th[0] + e, th[1] - e, th[2] + 0.5 * e, th[3] - 0.5 * e);
        let theta_dot =
            nalgebra::Vector4::new(thd[0] + 10.0 * e, thd[1], thd[2] - 10.0 * e, thd[3]);
        let (p, pd, pdd) = (p.into(), pd.into(), pdd.into());
        let start = Instant::now();
        let tau = step.step(t, &theta, &theta_dot, &p, &pd, &pdd);
        *slot = start.elapsed().as_nanos() as u64;
        black_box(tau.unwrap());
        if k % 1000 == 999 {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }
    let mean = ns.iter().sum::<u64>() as f64 / steps as f64 / 1e3;
    ns.sort_unstable();
    println!(
        "| computed_torque, Rust call without the C ABI | {:.2} | {:.2} | {:.2} | {:.1} | {:.2} | {:.1} % |",
        pct(&ns, 50.0),
        pct(&ns, 99.0),
        pct(&ns, 99.9),
        *ns.last().unwrap() as f64 / 1e3,
        mean,
        100.0 * pct(&ns, 99.9) / 250.0
    );
    unsafe { sf_robot_free(robot) };
}
