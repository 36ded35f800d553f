//! The noise-free sim1 run of the full reference path: tracking accuracy, deflection and
//! accelerations, printed (run with `--release -- --nocapture` for the timing).

use flexrobot::sim::{simulate, Controller, JointTrajectory, Scenario, Trajectory};
use nalgebra::DMatrix;
use std::time::Instant;

/// The tracking bound: the controller leaves the motor acceleration of the dynamic
/// deflection, $M_m\ddot\delta_{dyn}$, to its 10 Hz PD (see `sim::controller`), so at worst
/// the motor misses the whole dynamic deflection $\delta_{dyn} = \delta(\tau) - \delta(G)$
/// (the part the jerk-limited moves make within tens of ms, far above 10 Hz) and the
/// tool misses $\max\sigma_{\max}(J)\cdot\max\|\delta_{dyn}\|$.
fn tracking_bound(sc: &Scenario, tr: &Trajectory) -> f64 {
    let robot = &sc.nominal;
    let jt = JointTrajectory::new(robot, tr).unwrap();
    let ctrl = Controller::new(robot, &jt, sc.ts, &sc.controller).unwrap();
    let r = ctrl.reference();
    let mut d = robot.new_data();
    let (mut x, mut u) = (vec![0.0; 8], vec![0.0; 2]);
    let mut j = DMatrix::zeros(2, 2);
    let (mut smax, mut dmax) = (0.0f64, 0.0f64);
    for k in 0..jt.len() {
        let q = &jt.q[2 * k..2 * k + 2];
        robot.static_equilibrium(&mut d, q, &mut x, &mut u).unwrap();
        let dyn_defl: Vec<f64> = (0..2)
            .map(|i| (r.qa[2 * k + i] - r.qm[2 * k + i]) - (x[i] - x[2 + i]))
            .collect();
        dmax = dmax.max(dyn_defl[0].hypot(dyn_defl[1]));
        robot.tool_jacobian(&mut d, q, &mut j).unwrap();
        smax = smax.max(j.singular_values().max());
    }
    smax * dmax
}

#[test]
fn noise_free_sim1_tracks_the_reference_path() {
    let sc = Scenario::sim1().noise_free();
    let tr = Trajectory::reference_path(sc.ts).unwrap();
    let t0 = Instant::now();
    let ds = simulate(&sc, &tr, 0).unwrap();
    let wall = t0.elapsed();
    let robot = &sc.truth;
    let mut d = robot.new_data();
    let n = 2;
    let (mut e_max, mut e_sum, mut defl_max, mut a_max, mut a_tool_max) =
        (0.0f64, 0.0, 0.0f64, 0.0f64, 0.0f64);
    let mut pm = [0.0; 2];
    let mut u_max = [0.0f64; 2];
    let mut a_true_tool = 0.0f64;
    for k in 0..ds.len() {
        let x = ds.x_true.row(k);
        let (p, pr) = (ds.p_true.row(k), ds.p_ref.row(k));
        let e = (p[0] - pr[0]).hypot(p[1] - pr[1]);
        e_max = e_max.max(e);
        e_sum += e;
        robot.tool_position(&mut d, &x[n..2 * n], &mut pm).unwrap();
        defl_max = defl_max.max((p[0] - pm[0]).hypot(p[1] - pm[1]));
        let a = ds.a_true.row(k);
        a_max = a_max.max(a[0].abs()).max(a[1].abs());
        let ar = [tr.acceleration[2 * k], tr.acceleration[2 * k + 1]];
        a_tool_max = a_tool_max.max(ar[0].hypot(ar[1]));
        // true tool acceleration: a_s less gravity in the sensor (= tool) axes, sim1 sensor
        let phi = x[0] + x[1];
        let g = 9.81;
        let (ax, az) = (a[0] + g * phi.sin(), a[1] - g * phi.cos());
        a_true_tool = a_true_tool.max(ax.hypot(az));
        for i in 0..2 {
            u_max[i] = u_max[i].max(ds.u.at(k, i).abs());
        }
    }
    println!(
        "samples {}, wall {:?}, tracking error max {:.3} mm mean {:.3} mm, peak deflection ‖p(qa)−p(qm)‖ {:.3} mm, \
         peak |a_s| component {:.2} m/s², peak reference |p̈| {:.2} m/s², peak true |p̈| {:.2} m/s², peak |u| {:?} Nm",
        ds.len(),
        wall,
        e_max * 1e3,
        e_sum / ds.len() as f64 * 1e3,
        defl_max * 1e3,
        a_max,
        a_tool_max,
        a_true_tool,
        u_max
    );
    let bound = tracking_bound(&sc, &tr);
    println!("derived tracking bound {:.3} mm", bound * 1e3);
    assert!(
        e_max <= bound,
        "tracking error {e_max} above the bound {bound}"
    );
    // at rest at the end the tool is back on the first corner (gravity fully compensated)
    let last = ds.len() - 1;
    let (p, pr) = (ds.p_true.row(last), ds.p_ref.row(last));
    assert!(
        (p[0] - pr[0]).hypot(p[1] - pr[1]) < 0.1 * bound,
        "final error"
    );

    // with all the noise of MODEL.md and sim2's model errors it still tracks
    let sc2 = Scenario::sim2();
    let ds2 = simulate(&sc2, &tr, 1).unwrap();
    let e2 = (0..ds2.len())
        .map(|k| {
            let (p, pr) = (ds2.p_true.row(k), ds2.p_ref.row(k));
            (p[0] - pr[0]).hypot(p[1] - pr[1])
        })
        .fold(0.0, f64::max);
    println!("sim2 with noise: tracking error max {:.3} mm", e2 * 1e3);
    assert!(e2 <= 2.0 * bound, "sim2 tracking error {e2}");
}

#[test]
fn deflection_compensation_reduces_the_tracking_error() {
    let tr = Trajectory::reference_path(5e-4).unwrap();
    // (max, mean) of the tool tracking error
    let err = |sc: &Scenario| {
        let ds = simulate(sc, &tr, 0).unwrap();
        let e: Vec<f64> = (0..ds.len())
            .map(|k| {
                let (p, pr) = (ds.p_true.row(k), ds.p_ref.row(k));
                (p[0] - pr[0]).hypot(p[1] - pr[1])
            })
            .collect();
        (
            e.iter().copied().fold(0.0, f64::max),
            e.iter().sum::<f64>() / e.len() as f64,
        )
    };
    let full = Scenario::sim1().noise_free();
    let mut no_deflection = full.clone();
    no_deflection.controller.deflection_compensation = false;
    let mut no_friction = full.clone();
    no_friction.controller.friction_feedforward = false;
    let (e, e_d, e_f) = (err(&full), err(&no_deflection), err(&no_friction));
    println!(
        "tracking error (max, mean) mm: full {:.3?}, without deflection compensation {:.3?}, \
         without friction feedforward {:.3?}",
        [e.0 * 1e3, e.1 * 1e3],
        [e_d.0 * 1e3, e_d.1 * 1e3],
        [e_f.0 * 1e3, e_f.1 * 1e3]
    );
    // without it the static gear deflection under gravity (~1e-3 rad) shows at the tool
    assert!(e_d.0 > 2.0 * e.0 && e_d.1 > 2.0 * e.1, "{e:?} {e_d:?}");
}
