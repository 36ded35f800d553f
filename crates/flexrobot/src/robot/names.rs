//! What each entry of the state, input, disturbance and measurement is called, so that
//! an error says which component failed ("f(x, u) is not finite: q̇a of joint 1
//! (entry 12) is NaN") rather than only its index. Joints are counted from 1, as in the
//! parameter errors ("joint 2 gear ratio").

use super::Robot;

/// The state's four blocks of N, in the order of $x = (q_a, q_m, \dot q_a, \dot q_m)$.
const STATE_BLOCKS: [&str; 4] = ["qa", "qm", "q̇a", "q̇m"];
/// The disturbance's two blocks of N, in the order of $w = (v_a, v_m)$.
const DISTURBANCE_BLOCKS: [&str; 2] = ["va", "vm"];
/// The largest physical joint angle (rad): 1000 rad is 159 turns of an endless axis.
pub const ANGLE_LIMIT: f64 = 1e3;
/// The largest physical joint rate (rad/s), arm or motor side of the gear (the motor
/// angles are on the arm side): 10⁴ rad/s is 1.6 million rpm at the motor of a 1:100
/// gear.
pub const RATE_LIMIT: f64 = 1e4;
/// The sensor axes of the accelerometer and the gyro.
const AXES: [&str; 3] = ["x", "y", "z"];

impl Robot {
    /// What state entry `i` is: "qa of joint 1", …, "q̇m of joint N" (`x[i]` past the
    /// state's $4N$ entries).
    ///
    /// ```
    /// let robot = flexrobot::Robot::two_axis_nominal();
    /// assert_eq!(robot.state_name(5), "q̇a of joint 2");
    /// ```
    pub fn state_name(&self, i: usize) -> String {
        block_name(&STATE_BLOCKS, self.n_joints(), i).unwrap_or_else(|| format!("x[{i}]"))
    }

    /// The largest magnitude state entry `i` can physically have: [`ANGLE_LIMIT`] rad for
    /// the angles, [`RATE_LIMIT`] rad/s for the rates (unbounded past the state). A
    /// filter's prior beyond them (mean or standard deviation) is refused as an input
    /// error rather than diverging at the first sample.
    pub fn state_limit(&self, i: usize) -> f64 {
        let n = self.n_joints();
        match i / n.max(1) {
            0 | 1 => ANGLE_LIMIT,
            2 | 3 => RATE_LIMIT,
            _ => f64::INFINITY,
        }
    }

    /// What input entry `i` is: "u of joint 1", … (the motor torques; `u[i]` past them).
    pub fn input_name(&self, i: usize) -> String {
        block_name(&["u"], self.n_joints(), i).unwrap_or_else(|| format!("u[{i}]"))
    }

    /// What disturbance entry `i` is: "va of joint 1", …, "vm of joint N" (`w[i]` past
    /// the $2N$ entries).
    pub fn disturbance_name(&self, i: usize) -> String {
        block_name(&DISTURBANCE_BLOCKS, self.n_joints(), i).unwrap_or_else(|| format!("w[{i}]"))
    }

    /// What measurement row `i` is: "qm of joint 1", … for the encoders, then
    /// "accelerometer axis x", … for the accelerometer's axes, then "gyro axis x", … for
    /// the gyro's (`z[i]` past them).
    ///
    /// ```
    /// let robot = flexrobot::Robot::two_axis_nominal();
    /// assert_eq!(robot.measurement_name(0), "qm of joint 1");
    /// assert_eq!(robot.measurement_name(3), "accelerometer axis z");
    /// ```
    pub fn measurement_name(&self, i: usize) -> String {
        let n = self.n_joints();
        if i < n {
            return format!("qm of joint {}", i + 1);
        }
        let s = self.sensors();
        let acc = &s.accelerometer.axes;
        let gyro = s.gyro.as_ref().map_or(&[][..], |g| &g.axes[..]);
        let k = i - n;
        if let Some(&axis) = acc.get(k) {
            format!("accelerometer axis {}", AXES[axis])
        } else if let Some(&axis) = gyro.get(k - acc.len()) {
            format!("gyro axis {}", AXES[axis])
        } else {
            format!("z[{i}]")
        }
    }
}

/// "{block} of joint {j}" for entry `i` of consecutive blocks of `n` entries.
fn block_name(blocks: &[&str], n: usize, i: usize) -> Option<String> {
    let block = blocks.get(i.checked_div(n)?)?;
    Some(format!("{block} of joint {}", i % n + 1))
}
