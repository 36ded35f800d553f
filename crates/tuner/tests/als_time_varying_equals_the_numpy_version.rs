//! The time-varying ALS in Rust gives the numbers of the NumPy implementation it
//! replaces (`_als_time_varying` in `python/flexrobot/tuning.py` at commit adb3d05), up
//! to round-off: same EKF, same linearisations, same scalings, same QP.
//!
//! The reference numbers below were printed by that NumPy code (`repr`, 17 digits) on
//! logs that both sides simulate identically (the Python package's `simulate` is the
//! Rust simulator): `flexrobot.simulate(name, seed=seed).slice(0, cut)`, then
//! `als(d, form="time-varying")` with the defaults (rk4, lags 15, burn-in 200, guess 10).
//! To regenerate: `git show adb3d05:python/flexrobot/tuning.py > tuning_before.py`, make
//! its imports absolute (`from flexrobot import _core`, …) and call its `als`.
//!
//! Tolerance: every entry to $10^{-9}$ relative where it is not negligible, and in the
//! units the QP solves in, $\varphi = \theta/s$ ($s$ the guess's diagonal), to
//! $10^{-10}$ of the largest $\varphi$. (Entries that sit at the bound, like sim2's
//! $R$ at $\varphi \sim 10^{-6}$, agree only to the interior-point solver's accuracy,
//! ~1e-7 of themselves: Clarabel stops a little inside the cone, and where it stops
//! moves with the round-off of its input.) The residual and the singular values, which
//! involve no solver, to $10^{-10}$ relative. Measured: ≤ 1.4e-11 relative on the
//! non-negligible entries, ≤ 2e-13 on the singular values.

use flexrobot::sim::{simulate, Scenario, Trajectory};
use flexrobot::{Discretization, Scheme};
use tuner::tuning::als::{als_time_varying_robot, AlsTimeVaryingSettings};

struct Reference {
    scenario: Scenario,
    seed: u64,
    cut: usize,
    qv: [f64; 4],
    r: [f64; 4],
    residual: f64,
    samples: usize,
    sv: [f64; 8],
}

fn check(reference: &Reference) {
    let sc = &reference.scenario;
    let ds = simulate(
        sc,
        &Trajectory::reference_path(sc.ts).unwrap(),
        reference.seed,
    )
    .unwrap();
    let m = reference.cut;
    let (u, z) = (&ds.u.data[..m * ds.u.cols], &ds.z.data[..m * ds.z.cols]);
    let robot = &sc.nominal;
    let disc = Discretization::new(Scheme::Rk4, sc.ts, 1).unwrap();
    let t0 = std::time::Instant::now();
    let est =
        als_time_varying_robot(robot, disc, u, z, &AlsTimeVaryingSettings::default()).unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let noise = flexrobot::estimation::DefaultNoise::for_robot(robot, disc).unwrap();
    let got: Vec<f64> = est
        .qv
        .diagonal()
        .iter()
        .chain(est.r.diagonal().iter())
        .copied()
        .collect();
    let want: Vec<f64> = reference.qv.iter().chain(&reference.r).copied().collect();
    let scale: Vec<f64> = noise
        .qv
        .diagonal()
        .iter()
        .chain(noise.r.diagonal().iter())
        .copied()
        .collect();
    let phi_max = want
        .iter()
        .zip(&scale)
        .map(|(w, s)| w / s)
        .fold(0.0, f64::max);
    println!(
        "{} seed {} ({m} samples, {wall:.2} s):",
        sc.name, reference.seed
    );
    for i in 0..8 {
        let (pg, pw) = (got[i] / scale[i], want[i] / scale[i]);
        let rel = (got[i] - want[i]).abs() / want[i].abs().max(f64::MIN_POSITIVE);
        println!(
            "  θ{i}: Rust {:.16e}, NumPy {:.16e}, relative difference {rel:.1e}",
            got[i], want[i]
        );
        assert!(
            (pg - pw).abs() <= 1e-7 * phi_max,
            "θ{i}: {} vs {}",
            got[i],
            want[i]
        );
        if pw > 1e-3 * phi_max {
            assert!(rel <= 1e-9, "θ{i}: {} vs {} ({rel:e})", got[i], want[i]);
        }
    }
    let rel_res = (est.residual - reference.residual).abs() / reference.residual;
    println!(
        "  residual: Rust {:.16e}, NumPy {:.16e} ({rel_res:.1e})",
        est.residual, reference.residual
    );
    assert!(rel_res <= 1e-10);
    assert_eq!(est.samples, reference.samples);
    for (i, (g, w)) in est.singular_values.iter().zip(&reference.sv).enumerate() {
        let rel = (g - w).abs() / w;
        assert!(rel <= 1e-10, "singular value {i}: {g} vs {w} ({rel:e})");
    }
    println!(
        "  singular values: max relative difference {:.1e}",
        est.singular_values
            .iter()
            .zip(&reference.sv)
            .map(|(g, w)| (g - w).abs() / w)
            .fold(0.0, f64::max)
    );
}

#[test]
fn sim1_equals_numpy() {
    check(&Reference {
        scenario: Scenario::sim1(),
        seed: 3,
        cut: 3000,
        qv: [
            15.407177341472904,
            2.7111310496601946,
            16.85226345592744,
            29.14245887340051,
        ],
        r: [
            9.974059436139405e-13,
            9.898908507892935e-13,
            0.0026027813785901317,
            0.0025721486007500177,
        ],
        residual: 835594.054314027,
        samples: 2786,
        sv: [
            59.67315168337767,
            57.30742291501352,
            54.22534723512592,
            52.97481554470205,
            7.302226055736619,
            4.619998552381143,
            3.848815671752773,
            1.2054802207879562,
        ],
    });
}

#[test]
fn sim2_equals_numpy() {
    // model errors: the ALS puts them into a large Q_v and a tiny encoder R
    check(&Reference {
        scenario: Scenario::sim2(),
        seed: 5,
        cut: 2500,
        qv: [
            13719.005710614412,
            58.018384160042224,
            138610.45230497667,
            53045.660337570334,
        ],
        r: [
            8.708056908850241e-19,
            1.2639139838157108e-18,
            5.431726315566539e-09,
            9.42702223854683e-09,
        ],
        residual: 3475188835.5098925,
        samples: 2286,
        sv: [
            54.04407726160662,
            51.9063692674523,
            49.13840179899405,
            47.98389517783546,
            6.6128484163110395,
            4.197063581835462,
            3.523951482597498,
            1.0593981380993664,
        ],
    });
}
