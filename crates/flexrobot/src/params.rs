//! Joint flexibility and sensor parameters, with the nominal values of MODEL.md.

use crate::error::{Error, Result};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::fmt;

/// `Ok` if `value` is finite and `> 0` (`>= 0` where `zero_ok`), else an
/// [`Error::InvalidParameter`] named `name` (formatted only then).
pub(crate) fn check_sign(name: impl fmt::Display, value: f64, zero_ok: bool) -> Result<()> {
    let ok = if zero_ok { value >= 0.0 } else { value > 0.0 };
    if value.is_finite() && ok {
        return Ok(());
    }
    Err(Error::InvalidParameter {
        name: name.to_string(),
        value,
        reason: if zero_ok {
            "must be finite and >= 0"
        } else {
            "must be finite and > 0"
        },
    })
}

/// An [`Error::InvalidParameter`] for the first of `values` that is not finite and
/// `> 0`.
pub(crate) fn check_positive(values: &[(&str, f64)]) -> Result<()> {
    values
        .iter()
        .try_for_each(|&(name, value)| check_sign(name, value, false))
}

/// An [`Error::InvalidParameter`] for the first of `values` that is not finite and
/// `>= 0`.
pub(crate) fn check_non_negative(values: &[(&str, f64)]) -> Result<()> {
    values
        .iter()
        .try_for_each(|&(name, value)| check_sign(name, value, true))
}

/// `check_fields!(check(s, "prefix": a, b))` is `check(&[("prefix a", s.a), ("prefix b",
/// s.b)])`, `check` one of [`check_positive`] and [`check_non_negative`]: each field is
/// named as it is spelt, so that an error's name cannot drift from its field.
macro_rules! check_fields {
    ($check:ident($s:ident, $prefix:literal: $($field:ident),+ $(,)?)) => {
        $crate::params::$check(&[$((concat!($prefix, " ", stringify!($field)), $s.$field)),+])
    };
}
pub(crate) use check_fields;

/// One elastic joint, all quantities on the arm side of the gear (MODEL.md "Joints").
///
/// The motor-angle state $q_m$ is the motor shaft angle divided by the gear ratio, the
/// input $u$ the motor torque times the gear ratio. The gear transmits
/// $A = d(\dot q_a - \dot q_m) + k_1\delta + k_3\delta^3$, $\delta = q_a - q_m$, and the
/// motor loses $\kappa = -(f_v\dot q_m + f_c\tanh(\alpha\dot q_m))$ to friction.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointParams {
    /// Gear ratio r (> 0).
    pub gear_ratio: f64,
    /// Motor inertia on the motor side $J_m$ (kg m²); the arm-side inertia is $J_m r^2$.
    pub motor_inertia: f64,
    /// Linear gear stiffness $k_1$ (Nm/rad).
    pub k1: f64,
    /// Cubic gear stiffness $k_3$ (Nm/rad³), ≥ 0.
    pub k3: f64,
    /// Gear damping d (Nm s/rad), ≥ 0.
    pub damping: f64,
    /// Viscous motor friction $f_v$ (Nm s/rad), ≥ 0.
    pub viscous_friction: f64,
    /// Coulomb motor friction $f_c$ (Nm), ≥ 0.
    pub coulomb_friction: f64,
    /// Coulomb smoothing α (s/rad) of $\tanh(\alpha\dot q_m)$, > 0.
    pub coulomb_smoothing: f64,
}

impl JointParams {
    /// Axis 1 (the shoulder, the paper's axis 2) of MODEL.md.
    pub const NOMINAL_AXIS1: JointParams = JointParams {
        gear_ratio: 200.0,
        motor_inertia: 5.0e-3,
        k1: 7.0e5,
        k3: 1.2e11,
        damping: 500.0,
        viscous_friction: 150.0,
        coulomb_friction: 40.0,
        coulomb_smoothing: 100.0,
    };
    /// Axis 2 (the elbow, the paper's axis 3) of MODEL.md.
    pub const NOMINAL_AXIS2: JointParams = JointParams {
        gear_ratio: 150.0,
        motor_inertia: 4.0e-3,
        k1: 3.5e5,
        k3: 6.0e10,
        damping: 250.0,
        viscous_friction: 80.0,
        coulomb_friction: 25.0,
        coulomb_smoothing: 100.0,
    };

    /// Arm-side motor inertia $J_m r^2$ (kg m²): the diagonal entry of $M_m$.
    pub fn arm_side_motor_inertia(&self) -> f64 {
        self.motor_inertia * self.gear_ratio * self.gear_ratio
    }

    /// Check every field; `joint` names the joint in the error.
    pub fn validate(&self, joint: &str) -> Result<()> {
        let fields = [
            ("gear_ratio", self.gear_ratio, true),
            ("motor_inertia", self.motor_inertia, true),
            ("k1", self.k1, true),
            ("k3", self.k3, false),
            ("damping", self.damping, false),
            ("viscous_friction", self.viscous_friction, false),
            ("coulomb_friction", self.coulomb_friction, false),
            ("coulomb_smoothing", self.coulomb_smoothing, true),
        ];
        for (name, value, strict) in fields {
            check_sign(format_args!("joint {joint} {name}"), value, !strict)?;
        }
        Ok(())
    }
}

/// The tool-mounted accelerometer (MODEL.md "Sensors", the paper's (3.7)).
///
/// It sits at `offset` in the tool frame with its axes rotated by `rotation`
/// ($R_{ts}$: columns are the sensor axes in tool-frame coordinates), and measures the
/// components `axes` of $a_s = R_{ts}^\top f_t + b$, where $f_t$ is the specific force at
/// that point in tool axes and $b$ the bias.
#[derive(Clone, Debug, PartialEq)]
pub struct Accelerometer {
    /// $R_{ts}$, a rotation matrix (orthonormal, det +1).
    pub rotation: Matrix3<f64>,
    /// Position in the tool frame (m).
    pub offset: Vector3<f64>,
    /// Bias in sensor axes (m/s²).
    pub bias: Vector3<f64>,
    /// Measured sensor axes (0 = x, 1 = y, 2 = z), e.g. `[0, 2]` for the planar robot.
    pub axes: Vec<usize>,
    /// White-noise standard deviation per axis (m/s²).
    pub noise_std: f64,
}

impl Accelerometer {
    /// The nominal sensor of MODEL.md: at the TCP, axes of link 2, x and z measured.
    pub fn nominal_planar() -> Self {
        Self {
            rotation: Matrix3::identity(),
            offset: Vector3::zeros(),
            bias: Vector3::zeros(),
            axes: vec![0, 2],
            noise_std: 0.05,
        }
    }

    /// A sensor rotated by `angle` (rad) about the tool y axis, e.g. a mounting error.
    pub fn rotation_about_y(angle: f64) -> Matrix3<f64> {
        *Rotation3::from_axis_angle(&Vector3::y_axis(), angle).matrix()
    }

    /// Check the rotation is orthonormal, the axes valid, all numbers finite.
    pub fn validate(&self) -> Result<()> {
        ekf::check::check_finite("accelerometer offset", self.offset.as_slice())?;
        let names = [
            "accelerometer rotation",
            "accelerometer bias",
            "accelerometer axes",
        ];
        validate_mounting(
            names,
            &self.rotation,
            &self.bias,
            &self.axes,
            self.noise_std,
            "accelerometer noise_std",
        )
    }
}

/// A rate gyro in the tool frame (MODEL6.md "Sensors").
///
/// Its axes are rotated by `rotation` ($R_{gs}$: columns are the sensor axes in tool-frame
/// coordinates) and it measures the components `axes` of
/// $\omega_s = R_{gs}^\top\omega_t + b_g$, where $\omega_t$ is the tool frame's angular
/// velocity in tool axes (the same at every point of the rigid tool, so a gyro has no
/// offset) and $b_g$ the bias.
#[derive(Clone, Debug, PartialEq)]
pub struct Gyro {
    /// $R_{gs}$, a rotation matrix (orthonormal, det +1).
    pub rotation: Matrix3<f64>,
    /// Bias in sensor axes (rad/s).
    pub bias: Vector3<f64>,
    /// Measured sensor axes (0 = x, 1 = y, 2 = z).
    pub axes: Vec<usize>,
    /// White-noise standard deviation per axis (rad/s).
    pub noise_std: f64,
}

impl Gyro {
    /// The gyro of MODEL6.md: aligned with the tool frame, no bias, all three axes,
    /// σ = 1e-3 rad/s.
    pub fn nominal() -> Self {
        Self {
            rotation: Matrix3::identity(),
            bias: Vector3::zeros(),
            axes: vec![0, 1, 2],
            noise_std: 1e-3,
        }
    }

    /// Check the rotation is orthonormal, the axes valid, all numbers finite.
    pub fn validate(&self) -> Result<()> {
        let names = ["gyro rotation", "gyro bias", "gyro axes"];
        validate_mounting(
            names,
            &self.rotation,
            &self.bias,
            &self.axes,
            self.noise_std,
            "gyro noise_std",
        )
    }
}

/// The checks an accelerometer and a gyro share: a proper rotation, a finite bias, 1 to
/// 3 distinct axes out of x, y, z and a positive noise level. `names` are the rotation's,
/// the bias's and the axes' names in errors ("gyro rotation"), `noise_name` the noise's.
fn validate_mounting(
    names: [&'static str; 3], rotation: &Matrix3<f64>, bias: &Vector3<f64>, axes: &[usize],
    noise_std: f64, noise_name: &str,
) -> Result<()> {
    let [rotation_name, bias_name, setting] = names;
    ekf::check::check_finite(rotation_name, rotation.as_slice())?;
    ekf::check::check_finite(bias_name, bias.as_slice())?;
    let err = (rotation.transpose() * rotation - Matrix3::identity()).norm();
    if err > 1e-9 || rotation.determinant() < 0.0 {
        // what was found: how far from orthonormal, or (orthonormal) a reflection
        let (what, value) = if err > 1e-9 {
            ("‖RᵀR − I‖", err)
        } else {
            ("det R", rotation.determinant())
        };
        return Err(Error::InvalidParameter {
            name: format!("{rotation_name} {what}"),
            value,
            reason: "must be a proper rotation matrix (RᵀR = I, det R = +1)",
        });
    }
    if axes.is_empty() || axes.len() > 3 || axes.iter().any(|&a| a > 2) {
        return Err(Error::InvalidSetting {
            name: setting,
            reason: format!("{axes:?}: need 1 to 3 distinct axes out of 0, 1, 2"),
        });
    }
    let mut seen = [false; 3];
    for &a in axes {
        if seen[a] {
            return Err(Error::InvalidSetting {
                name: setting,
                reason: format!("{axes:?}: axis {a} repeated"),
            });
        }
        seen[a] = true;
    }
    check_positive(&[(noise_name, noise_std)])
}

/// The sensors: motor encoders, the accelerometer and, optionally, a gyro.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensors {
    /// Encoder white-noise standard deviation, arm side (rad).
    pub encoder_noise_std: f64,
    /// The accelerometer.
    pub accelerometer: Accelerometer,
    /// The gyro, if the robot has one (the two-axis robot of MODEL.md has none).
    pub gyro: Option<Gyro>,
}

impl Sensors {
    /// The sensors of MODEL.md: σ = 1e-6 rad encoders, σ = 0.05 m/s² accelerometer.
    pub fn nominal_planar() -> Self {
        Self {
            encoder_noise_std: 1e-6,
            accelerometer: Accelerometer::nominal_planar(),
            gyro: None,
        }
    }

    /// Number of accelerometer rows $n_a$ of the measurement.
    pub fn n_accelerometer(&self) -> usize {
        self.accelerometer.axes.len()
    }

    /// Number of gyro rows $n_g$ of the measurement (0 without a gyro).
    pub fn n_gyro(&self) -> usize {
        self.gyro.as_ref().map_or(0, |g| g.axes.len())
    }

    /// Validate every sensor.
    pub fn validate(&self) -> Result<()> {
        check_positive(&[("encoder_noise_std", self.encoder_noise_std)])?;
        self.accelerometer.validate()?;
        self.gyro.as_ref().map_or(Ok(()), Gyro::validate)
    }
}
