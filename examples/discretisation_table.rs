//! The discretisation study of the nominal two-axis robot at the first path corner:
//! its continuous flexible modes, how much each scheme damps them per sample, then
//! accuracy and stability of Euler and RK4 with sub-steps at Ts = 0.25, 0.5, 1, 2 ms.
//!
//! ```text
//! cargo run --release --example discretisation_table
//! ```

use flexrobot::study::{default_variants, discretisation_study, format_table, reference_pose};
use flexrobot::Robot;
use nalgebra::Complex;

const TS: [f64; 4] = [0.25e-3, 0.5e-3, 1e-3, 2e-3];

fn main() -> flexrobot::Result<()> {
    let robot = Robot::two_axis_nominal();
    let qa = reference_pose();
    println!("reference pose qa = ({:.6}, {:.6}) rad", qa[0], qa[1]);
    println!("continuous flexible modes (linearised at the static equilibrium):");
    let modes = robot.modes(&qa)?;
    for m in &modes {
        println!(
            "  {:7.3} Hz  damping {:5.2} %  λ = {:.3} ± {:.3}i 1/s  Euler needs h ≤ 2ζ/ω = {:.3} ms",
            m.frequency_hz,
            100.0 * m.damping_ratio,
            m.re,
            m.im,
            1e3 * 2.0 * m.damping_ratio / (2.0 * std::f64::consts::PI * m.frequency_hz)
        );
    }

    // per-sample amplitude factor of each mode: exact e^{Re λ Ts}, Euler |1 + z|,
    // RK4 |1 + z + z²/2 + z³/6 + z⁴/24| with z = λ Ts (one sub-step)
    println!("\nper-sample amplitude factor of each mode (one sub-step):");
    println!(
        "{:>7} {:>9} {:>10} {:>10} {:>10}",
        "Ts ms", "mode Hz", "exact", "Euler", "RK4"
    );
    for ts in TS {
        for m in &modes {
            let z = Complex::new(m.re, m.im) * ts;
            let rk4 = Complex::new(1.0, 0.0) + z + z * z / 2.0 + z.powu(3) / 6.0 + z.powu(4) / 24.0;
            println!(
                "{:>7.3} {:>9.3} {:>10.6} {:>10.6} {:>10.6}",
                ts * 1e3,
                m.frequency_hz,
                (m.re * ts).exp(),
                (Complex::new(1.0, 0.0) + z).norm(),
                rk4.norm()
            );
        }
    }

    println!();
    let rows = discretisation_study(&robot, &TS, &default_variants(), 2024)?;
    print!("{}", format_table(&rows));
    Ok(())
}
