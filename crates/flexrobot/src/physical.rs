//! The physical parameters a user identifies offline or estimates online: one
//! [`Quantity`] (a joint's $k_1$, $k_3$, $d$, $f_v$, $f_c$, $J_m$, a link's mass, the
//! accelerometer's bias, position or orientation) of one joint, link or sensor axis,
//! named as in parameter strings (`"k1[0]"`, `"fv"`, `"acc_rotation"`).
//!
//! The joint quantities enter the dynamics (the paper's (3.2)) only through the gear
//! torque $A_i(x) = d_i\dot\delta_i + k_{1,i}\delta_i + k_{3,i}\delta_i^3$, the friction
//! $\kappa_i$ and the motor inertia, exactly where the torque disturbances
//! $w = (v_a, v_m)$ of (4.1) enter; so their derivatives are those of $w$ times a
//! torque: $\partial f/\partial\theta = (\partial f/\partial w)\,S(x)$
//! ([`Robot::parameter_torques`]), which the discretisation carries through its stages
//! as it carries $\partial f/\partial w$ (the joint EKF of
//! [`crate::estimation::ParameterSystem`]).

use crate::arm::{Arm, TwoAxisArm};
use crate::error::{Error, Result};
use crate::robot::Robot;
use nalgebra::DMatrix;

/// Which physical quantity a [`PhysicalParameter`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Linear gear stiffness $k_1$ of a joint (Nm/rad).
    K1,
    /// Cubic gear stiffness $k_3$ of a joint (Nm/rad³).
    K3,
    /// Gear damping $d$ of a joint (Nm s/rad).
    Damping,
    /// Viscous motor friction $f_v$ of a joint (Nm s/rad).
    ViscousFriction,
    /// Coulomb motor friction $f_c$ of a joint (Nm).
    CoulombFriction,
    /// Motor inertia $J_m$ of a joint (kg m²).
    MotorInertia,
    /// Mass of a link (kg); its inertia scales with it, its centre of mass stays (a
    /// payload of the same shape).
    LinkMass,
    /// Accelerometer bias along a sensor axis x, y, z (m/s²).
    AccelerometerBias,
    /// Accelerometer position in the tool frame, x, y, z (m).
    AccelerometerOffset,
    /// Accelerometer orientation: component x, y, z of the rotation vector of its
    /// rotation matrix (rad; for small angles, the angle about that tool axis).
    AccelerometerRotation,
    /// Gyro bias along a sensor axis x, y, z (rad/s).
    GyroBias,
    /// Gyro orientation: component x, y, z of the rotation vector of its rotation
    /// matrix (rad).
    GyroRotation,
    /// A link's centre of mass along its frame's x axis (m; for the planar two-axis
    /// arm, the distance along the link).
    CenterOfMassX,
    /// A link's centre of mass along its frame's y axis (m; a chain's links only).
    CenterOfMassY,
    /// A link's centre of mass along its frame's z axis (m; a chain's links only).
    CenterOfMassZ,
    /// A link's moment of inertia about its centre of mass, about its frame's x axis
    /// (kg m²; a chain's links only): the diagonal entry $I_{xx}$ of its inertia tensor.
    InertiaXX,
    /// As [`Quantity::InertiaXX`] about the y axis ($I_{yy}$; for the planar two-axis
    /// arm, the link's inertia about its centre, the one it turns about).
    InertiaYY,
    /// As [`Quantity::InertiaXX`] about the z axis ($I_{zz}$; a chain's links only).
    InertiaZZ,
}

impl Quantity {
    /// The name in parameter strings (`"k1"`, `"fv"`, …).
    pub fn key(self) -> &'static str {
        match self {
            Quantity::K1 => "k1",
            Quantity::K3 => "k3",
            Quantity::Damping => "d",
            Quantity::ViscousFriction => "fv",
            Quantity::CoulombFriction => "fc",
            Quantity::MotorInertia => "jm",
            Quantity::LinkMass => "mass",
            Quantity::AccelerometerBias => "acc_bias",
            Quantity::AccelerometerOffset => "acc_offset",
            Quantity::AccelerometerRotation => "acc_rotation",
            Quantity::GyroBias => "gyro_bias",
            Quantity::GyroRotation => "gyro_rotation",
            Quantity::CenterOfMassX => "com_x",
            Quantity::CenterOfMassY => "com_y",
            Quantity::CenterOfMassZ => "com_z",
            Quantity::InertiaXX => "inertia_xx",
            Quantity::InertiaYY => "inertia_yy",
            Quantity::InertiaZZ => "inertia_zz",
        }
    }

    /// Every quantity, in the order of the docs.
    pub const ALL: [Quantity; 18] = [
        Quantity::K1,
        Quantity::K3,
        Quantity::Damping,
        Quantity::ViscousFriction,
        Quantity::CoulombFriction,
        Quantity::MotorInertia,
        Quantity::LinkMass,
        Quantity::AccelerometerBias,
        Quantity::AccelerometerOffset,
        Quantity::AccelerometerRotation,
        Quantity::GyroBias,
        Quantity::GyroRotation,
        Quantity::CenterOfMassX,
        Quantity::CenterOfMassY,
        Quantity::CenterOfMassZ,
        Quantity::InertiaXX,
        Quantity::InertiaYY,
        Quantity::InertiaZZ,
    ];

    /// Whether the quantity is a joint's ($k_1$, $k_3$, $d$, $f_v$, $f_c$, $J_m$): one
    /// that enters the dynamics through a torque ([`Robot::parameter_torques`]) and that
    /// a filter can estimate online.
    pub fn is_joint(self) -> bool {
        matches!(
            self,
            Quantity::K1
                | Quantity::K3
                | Quantity::Damping
                | Quantity::ViscousFriction
                | Quantity::CoulombFriction
                | Quantity::MotorInertia
        )
    }

    /// Whether the quantity is positive (identified in $\log\theta$) rather than signed.
    pub fn is_positive(self) -> bool {
        !matches!(
            self,
            Quantity::AccelerometerBias
                | Quantity::AccelerometerOffset
                | Quantity::AccelerometerRotation
                | Quantity::GyroBias
                | Quantity::GyroRotation
                | Quantity::CenterOfMassX
                | Quantity::CenterOfMassY
                | Quantity::CenterOfMassZ
        )
    }
}

/// One identifiable parameter: a [`Quantity`] of joint, link or sensor axis `index`
/// (0-based). Written `k1[0]`, `fv[1]`, `mass[1]`, `acc_bias[2]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PhysicalParameter {
    /// What it is.
    pub quantity: Quantity,
    /// Of which joint (joint quantities), link ([`Quantity::LinkMass`]) or sensor axis.
    pub index: usize,
}

impl std::fmt::Display for PhysicalParameter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}[{}]", self.quantity.key(), self.index)
    }
}

impl PhysicalParameter {
    /// The parameters `names` of `robot`: `"k1[0]"` one, `"k1"` that quantity of every
    /// joint (or link, or the three accelerometer axes). Errors name an unknown quantity,
    /// an index the robot does not have, and a parameter given twice.
    pub fn parse_all(robot: &Robot, names: &[&str]) -> Result<Vec<Self>> {
        let mut out: Vec<Self> = Vec::new();
        for name in names {
            let (key, index) = match name.split_once('[') {
                Some((k, rest)) => {
                    let i = rest
                        .strip_suffix(']')
                        .and_then(|s| s.trim().parse::<usize>().ok())
                        .ok_or_else(|| Error::InvalidSetting {
                            name: "physical parameter",
                            reason: format!("{name:?}: expected quantity[index], e.g. k1[0]"),
                        })?;
                    (k.trim(), Some(i))
                }
                None => (name.trim(), None),
            };
            let quantity = Quantity::ALL
                .into_iter()
                .find(|q| q.key() == key.to_ascii_lowercase())
                .ok_or_else(|| Error::InvalidSetting {
                    name: "physical parameter",
                    reason: format!(
                        "{name:?}: unknown quantity {key:?}; expected one of {}",
                        Quantity::ALL.map(|q| q.key()).join(", ")
                    ),
                })?;
            let count = Self::count(robot, quantity);
            if count == 0 {
                return Err(Error::InvalidSetting {
                    name: "physical parameter",
                    reason: match quantity {
                        Quantity::GyroBias | Quantity::GyroRotation => {
                            format!("{name:?}: the robot has no gyro")
                        }
                        Quantity::InertiaXX | Quantity::InertiaZZ => format!(
                            "{name:?}: the planar arm's links turn about y only (inertia_yy \
                             only)"
                        ),
                        _ => format!(
                            "{name:?}: the planar arm's links have their centres of mass on \
                             the link (com_x only)"
                        ),
                    },
                });
            }
            let indices: Vec<usize> = match index {
                Some(i) if i < count => vec![i],
                Some(i) => {
                    return Err(Error::InvalidSetting {
                        name: "physical parameter",
                        reason: format!(
                            "{name:?}: index {i} out of range, the robot has {count} (0-based)"
                        ),
                    })
                }
                None => (0..count).collect(),
            };
            for index in indices {
                let p = Self { quantity, index };
                if out.contains(&p) {
                    return Err(Error::InvalidSetting {
                        name: "physical parameter",
                        reason: format!("{p} is given twice"),
                    });
                }
                out.push(p);
            }
        }
        if out.is_empty() {
            return Err(Error::InvalidSetting {
                name: "physical parameter",
                reason: "no parameter given".into(),
            });
        }
        Ok(out)
    }

    /// How many of `quantity` the robot has (joints, links or sensor axes; 0 for a gyro
    /// quantity without a gyro, or a centre of mass off the link of the planar arm).
    pub fn count(robot: &Robot, quantity: Quantity) -> usize {
        match quantity {
            Quantity::AccelerometerBias
            | Quantity::AccelerometerOffset
            | Quantity::AccelerometerRotation => 3,
            Quantity::GyroBias | Quantity::GyroRotation => {
                if robot.sensors().gyro.is_some() {
                    3
                } else {
                    0
                }
            }
            Quantity::CenterOfMassY
            | Quantity::CenterOfMassZ
            | Quantity::InertiaXX
            | Quantity::InertiaZZ
                if matches!(robot.arm(), Arm::TwoAxis(_)) =>
            {
                0
            }
            _ => robot.n_joints(),
        }
    }

    /// That `robot` has this parameter: its index below [`Self::count`] of its quantity
    /// (the fields are public, so a parameter need not come from [`Self::parse_all`]).
    pub fn check(&self, robot: &Robot) -> Result<()> {
        let count = Self::count(robot, self.quantity);
        if self.index < count {
            Ok(())
        } else {
            Err(Error::InvalidSetting {
                name: "physical parameter",
                reason: format!(
                    "{self}: index {} out of range, the robot has {count} (0-based)",
                    self.index
                ),
            })
        }
    }

    /// Its value in `robot`; an error if the robot does not have it ([`Self::check`]).
    pub fn value(&self, robot: &Robot) -> Result<f64> {
        self.check(robot)?;
        Ok(self.value_of(robot))
    }

    /// [`Self::value`] of a parameter already checked against `robot`.
    pub(crate) fn value_of(&self, robot: &Robot) -> f64 {
        let i = self.index;
        let j = &robot.joints()[i.min(robot.n_joints() - 1)];
        match self.quantity {
            Quantity::K1 => j.k1,
            Quantity::K3 => j.k3,
            Quantity::Damping => j.damping,
            Quantity::ViscousFriction => j.viscous_friction,
            Quantity::CoulombFriction => j.coulomb_friction,
            Quantity::MotorInertia => j.motor_inertia,
            Quantity::LinkMass => link_mass(robot.arm(), i),
            Quantity::AccelerometerBias => robot.sensors().accelerometer.bias[i],
            Quantity::AccelerometerOffset => robot.sensors().accelerometer.offset[i],
            Quantity::AccelerometerRotation => {
                rotation_vector(&robot.sensors().accelerometer.rotation)[i]
            }
            Quantity::GyroBias => robot
                .sensors()
                .gyro
                .as_ref()
                .map_or(f64::NAN, |g| g.bias[i]),
            Quantity::GyroRotation => robot
                .sensors()
                .gyro
                .as_ref()
                .map_or(f64::NAN, |g| rotation_vector(&g.rotation)[i]),
            Quantity::CenterOfMassX | Quantity::CenterOfMassY | Quantity::CenterOfMassZ => {
                link_com(robot.arm(), i, self.quantity.com_axis())
            }
            Quantity::InertiaXX | Quantity::InertiaYY | Quantity::InertiaZZ => {
                link_inertia(robot.arm(), i, self.quantity.inertia_axis())
            }
        }
    }

    /// `robot` with this parameter set to `value` (validated as the robot's constructors
    /// validate it); an error if the robot does not have the parameter ([`Self::check`]).
    pub fn apply(&self, robot: &Robot, value: f64) -> Result<Robot> {
        self.check(robot)?;
        let i = self.index;
        Ok(match self.quantity {
            Quantity::LinkMass => {
                let arm = match robot.arm() {
                    Arm::TwoAxis(a) => {
                        let mut p = *a.params();
                        let (m, inertia) = if i == 0 {
                            (&mut p.m1, &mut p.i1)
                        } else {
                            (&mut p.m2, &mut p.i2)
                        };
                        *inertia *= value / *m;
                        *m = value;
                        Arm::TwoAxis(TwoAxisArm::new(p)?)
                    }
                    Arm::Chain(c) => Arm::Chain(c.scale_link_mass(i, value / c.links()[i].mass)?),
                };
                robot.with_arm(arm)?
            }
            Quantity::AccelerometerBias => {
                let mut s = robot.sensors().clone();
                s.accelerometer.bias[i] = value;
                robot.with_sensors(s)?
            }
            Quantity::AccelerometerOffset => {
                let mut s = robot.sensors().clone();
                s.accelerometer.offset[i] = value;
                robot.with_sensors(s)?
            }
            Quantity::AccelerometerRotation => {
                let mut s = robot.sensors().clone();
                let mut w = rotation_vector(&s.accelerometer.rotation);
                w[i] = value;
                s.accelerometer.rotation = nalgebra::Rotation3::from_scaled_axis(w).into_inner();
                robot.with_sensors(s)?
            }
            Quantity::GyroBias | Quantity::GyroRotation => {
                let mut s = robot.sensors().clone();
                let Some(g) = s.gyro.as_mut() else {
                    return Err(Error::InvalidSetting {
                        name: "physical parameter",
                        reason: format!("{self}: the robot has no gyro"),
                    });
                };
                if self.quantity == Quantity::GyroBias {
                    g.bias[i] = value;
                } else {
                    let mut w = rotation_vector(&g.rotation);
                    w[i] = value;
                    g.rotation = nalgebra::Rotation3::from_scaled_axis(w).into_inner();
                }
                robot.with_sensors(s)?
            }
            Quantity::CenterOfMassX | Quantity::CenterOfMassY | Quantity::CenterOfMassZ => {
                let axis = self.quantity.com_axis();
                let arm = match robot.arm() {
                    Arm::TwoAxis(a) if axis == 0 => {
                        // the planar arm keeps the centre as a fraction of the link length
                        let mut p = *a.params();
                        if i == 0 {
                            p.c1 = value / p.l1;
                        } else {
                            p.c2 = value / p.l2;
                        }
                        Arm::TwoAxis(TwoAxisArm::new(p)?)
                    }
                    Arm::TwoAxis(_) => {
                        return Err(Error::InvalidSetting {
                            name: "physical parameter",
                            reason: format!(
                                "{self}: the planar arm's centres of mass lie on the links"
                            ),
                        })
                    }
                    Arm::Chain(c) => Arm::Chain(c.with_link_com(i, axis, value)?),
                };
                robot.with_arm(arm)?
            }
            Quantity::InertiaXX | Quantity::InertiaYY | Quantity::InertiaZZ => {
                let axis = self.quantity.inertia_axis();
                let arm = match robot.arm() {
                    Arm::TwoAxis(a) if axis == 1 => {
                        let mut p = *a.params();
                        if i == 0 {
                            p.i1 = value;
                        } else {
                            p.i2 = value;
                        }
                        Arm::TwoAxis(TwoAxisArm::new(p)?)
                    }
                    Arm::TwoAxis(_) => {
                        return Err(Error::InvalidSetting {
                            name: "physical parameter",
                            reason: format!("{self}: the planar arm's links turn about y only"),
                        })
                    }
                    Arm::Chain(c) => Arm::Chain(c.with_link_inertia(i, axis, value)?),
                };
                robot.with_arm(arm)?
            }
            q => {
                let mut joints = robot.joints().to_vec();
                let j = &mut joints[i];
                *match q {
                    Quantity::K1 => &mut j.k1,
                    Quantity::K3 => &mut j.k3,
                    Quantity::Damping => &mut j.damping,
                    Quantity::ViscousFriction => &mut j.viscous_friction,
                    Quantity::CoulombFriction => &mut j.coulomb_friction,
                    _ => &mut j.motor_inertia,
                } = value;
                robot.with_joints(joints)?
            }
        })
    }
}

/// The rotation vector (axis × angle) of a rotation matrix.
fn rotation_vector(r: &nalgebra::Matrix3<f64>) -> nalgebra::Vector3<f64> {
    nalgebra::Rotation3::from_matrix_unchecked(*r).scaled_axis()
}

impl Quantity {
    /// The axis (0, 1, 2) of a centre-of-mass quantity.
    fn com_axis(self) -> usize {
        match self {
            Quantity::CenterOfMassY => 1,
            Quantity::CenterOfMassZ => 2,
            _ => 0,
        }
    }

    fn inertia_axis(self) -> usize {
        match self {
            Quantity::InertiaYY => 1,
            Quantity::InertiaZZ => 2,
            _ => 0,
        }
    }
}

/// Link `i`'s moment of inertia about its centre, about `axis` of its frame (the
/// two-axis arm's about y; NaN about the other two).
fn link_inertia(arm: &Arm, i: usize, axis: usize) -> f64 {
    match arm {
        Arm::TwoAxis(a) => {
            let p = a.params();
            match (axis, i) {
                (1, 0) => p.i1,
                (1, _) => p.i2,
                _ => f64::NAN,
            }
        }
        Arm::Chain(c) => c.links()[i].inertia[(axis, axis)],
    }
}

/// Link `i`'s centre of mass along `axis` of its frame (the two-axis arm's along the
/// link).
fn link_com(arm: &Arm, i: usize, axis: usize) -> f64 {
    match arm {
        Arm::TwoAxis(a) => {
            let p = a.params();
            if axis != 0 {
                0.0
            } else if i == 0 {
                p.c1 * p.l1
            } else {
                p.c2 * p.l2
            }
        }
        Arm::Chain(c) => c.links()[i].com[axis],
    }
}

fn link_mass(arm: &Arm, i: usize) -> f64 {
    match arm {
        Arm::TwoAxis(a) => {
            if i == 0 {
                a.params().m1
            } else {
                a.params().m2
            }
        }
        Arm::Chain(c) => c.links()[i].mass,
    }
}

impl Robot {
    /// The torques $S(x)$ (2N × p, one column per parameter of `params`, all joint
    /// quantities) through which the parameters enter the dynamics:
    /// $\partial f/\partial\theta = (\partial f/\partial w)\,S(x)$ with
    /// $w = (v_a, v_m)$ of (4.1), at the state `x` (4N) where $f$ is `xdot` (4N).
    ///
    /// The gear torque $A_i = d_i\dot\delta_i + k_{1,i}\delta_i + k_{3,i}\delta_i^3$
    /// ($\delta_i = q_{a,i} - q_{m,i}$) acts as $-A_i$ on the arm and $+A_i$ on the
    /// motor, so a gear parameter's column is $-g$ in row $i$ and $+g$ in row $N+i$ with
    /// $g = \partial A_i/\partial\theta$ ($\delta_i$, $\delta_i^3$, $\dot\delta_i$). The friction
    /// $\kappa_i = -f_v\dot q_{m,i} - f_c\tanh(c\,\dot q_{m,i})$ acts on the motor only:
    /// $-\dot q_{m,i}$ and $-\tanh(c\,\dot q_{m,i})$ in row $N+i$. The motor inertia
    /// scales the motor's acceleration, $\partial\ddot q_{m,i}/\partial J_{m,i} =
    /// -\ddot q_{m,i}/J_{m,i}$, which is row $N+i$ at $-\ddot q_{m,i} r_i^2$ (the torque
    /// that $v_{m,i}$ would need for it).
    ///
    /// # Panics
    /// If a parameter is not a joint quantity ([`Quantity::is_joint`]) or the sizes do
    /// not agree (callers check both once, when they are built).
    pub fn parameter_torques(
        &self, x: &[f64], xdot: &[f64], params: &[PhysicalParameter], s: &mut DMatrix<f64>,
    ) {
        let n = self.n_joints();
        assert!(
            x.len() == 4 * n && xdot.len() == 4 * n && s.shape() == (2 * n, params.len()),
            "parameter_torques: sizes do not agree"
        );
        s.fill(0.0);
        for (c, p) in params.iter().enumerate() {
            let (arm, motor) = self.parameter_torque(x, xdot[3 * n + p.index], p);
            s[(p.index, c)] = arm;
            s[(n + p.index, c)] = motor;
        }
    }

    /// Parameter `p`'s column of [`Self::parameter_torques`] in its two nonzero rows
    /// (arm row $i$, motor row $N+i$ of joint $i$), with `qdd_m` the motor's
    /// acceleration $\ddot q_{m,i}$.
    pub(crate) fn parameter_torque(
        &self, x: &[f64], qdd_m: f64, p: &PhysicalParameter,
    ) -> (f64, f64) {
        let n = self.n_joints();
        let i = p.index;
        let j = &self.joints()[i];
        let delta = x[i] - x[n + i];
        let rate = x[2 * n + i] - x[3 * n + i];
        let qmd = x[3 * n + i];
        match p.quantity {
            Quantity::K1 => (-delta, delta),
            Quantity::K3 => (-delta.powi(3), delta.powi(3)),
            Quantity::Damping => (-rate, rate),
            Quantity::ViscousFriction => (0.0, -qmd),
            Quantity::CoulombFriction => (0.0, -(j.coulomb_smoothing * qmd).tanh()),
            Quantity::MotorInertia => (0.0, -qdd_m * j.gear_ratio * j.gear_ratio),
            q => panic!("parameter_torques: {} is not a joint quantity", q.key()),
        }
    }
}
