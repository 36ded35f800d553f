//! Robot descriptions: a URDF for the rigid arm and a TOML file for the joint
//! flexibility and the sensors.
//!
//! # The URDF
//! The kinematic tree is walked from its root to the tool link named in the flexibility
//! file. On that path
//! - `revolute` and `continuous` joints become the joints of a [`SerialChain`]
//!   (limits, dynamics and visuals are not used);
//! - `fixed` joints are merged: their transforms are composed into the next joint's
//!   origin (or the tool frame), and the inertia of the rigidly attached links is added
//!   to the moving link that carries them;
//! - `prismatic`, `planar`, `floating` and `spherical` joints are errors.
//!
//! Links attached by fixed joints off the path (a camera bracket, a flange) are merged
//! into the link that carries them; subtrees behind movable joints off the path (e.g.
//! gripper fingers) are not part of the chain and are ignored. The root link is the
//! world frame (z up); what is fixed to it has no effect on the dynamics.
//!
//! Inertia is merged with the parallel-axis theorem: with masses $m_k$, centres of mass
//! $c_k$ and inertias $I_k$ (about $c_k$) in the moving link's frame,
//! $$m = \textstyle\sum_k m_k,\quad c = \sum_k m_k c_k / m,\quad
//!   I = \sum_k I_k + m_k\big(\lVert d_k\rVert^2 E - d_k d_k^\top\big),\ d_k = c_k - c.$$
//! An `<origin rpy>` is $R = R_z(\text{yaw})\,R_y(\text{pitch})\,R_x(\text{roll})$; an
//! `<inertial>` origin rotates its tensor into the link frame, $R I R^\top$.
//!
//! # The flexibility file
//! A TOML file, see `robots/two_axis.flex.toml`:
//! ```toml
//! tool_link = "tool"          # the URDF link whose frame is the tool frame
//! task_axes = ["x", "z"]      # reported components of the tool position
//! encoder_noise_std = 1e-6    # rad
//! gravity = 9.81              # optional, m/s² along world −z
//!
//! [accelerometer]             # in the tool frame
//! offset = [0.0, 0.0, 0.0]    # m (optional, default 0)
//! rpy = [0.0, 0.0, 0.0]       # sensor axes R_ts = Rz Ry Rx (optional, default 0)
//! bias = [0.0, 0.0, 0.0]      # m/s², sensor axes (optional, default 0)
//! axes = ["x", "z"]           # measured sensor axes
//! noise_std = 0.05            # m/s²
//!
//! [gyro]                      # optional: a rate gyro in the tool frame (MODEL6.md)
//! rpy = [0.0, 0.0, 0.0]       # sensor axes R_gs (optional, default 0)
//! bias = [0.0, 0.0, 0.0]      # rad/s, sensor axes (optional, default 0)
//! axes = ["x", "y", "z"]      # measured sensor axes
//! noise_std = 1e-3            # rad/s
//!
//! [joints.joint1]             # one table per movable URDF joint of the chain
//! gear_ratio = 200.0
//! motor_inertia = 5.0e-3
//! k1 = 7.0e5
//! k3 = 1.2e11
//! damping = 500.0
//! viscous_friction = 150.0
//! coulomb_friction = 40.0
//! coulomb_smoothing = 100.0
//! ```
//! Either sensor's mounting may be given as `rotation = [[…], […], […]]` (rows of the
//! matrix whose columns are the sensor axes in tool axes) instead of `rpy`, not both.
//! The fields of each joint table are exactly those of [`JointParams`]. Unknown fields
//! are errors.
//!
//! ```
//! let robot = flexrobot::urdf::two_axis_from_urdf().unwrap();
//! assert_eq!((robot.n_joints(), robot.n_measurement()), (2, 4));
//! ```

use crate::arm::{Arm, ChainJoint, ChainLink, SerialChain};
use crate::error::{Error, Result};
use crate::params::{Accelerometer, Gyro, JointParams, Sensors};
use crate::robot::Robot;
use nalgebra::{Matrix3, Vector3};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;

/// The two-axis robot of MODEL.md as URDF (`robots/two_axis.urdf`).
pub const TWO_AXIS_URDF: &str = include_str!("../robots/two_axis.urdf");

/// The joint flexibility and sensors of the two-axis robot (`robots/two_axis.flex.toml`).
pub const TWO_AXIS_FLEX: &str = include_str!("../robots/two_axis.flex.toml");

/// The six-axis robot of MODEL6.md (`robots/six_axis.urdf`): a KUKA KR 210 R2700 class
/// arm with a 60 kg spindle, the sources of its numbers in the file's opening comment.
pub const SIX_AXIS_URDF: &str = include_str!("../robots/six_axis.urdf");

/// The joint flexibility and the IMU of the six-axis robot (`robots/six_axis.flex.toml`),
/// with the modes and deflections they give in its comments.
pub const SIX_AXIS_FLEX: &str = include_str!("../robots/six_axis.flex.toml");

const URDF_STRING: &str = "<urdf string>";
const FLEX_STRING: &str = "<flexibility string>";

/// The constructors of the Python `Robot` class, on the Rust [`Robot`] too.
impl Robot {
    /// A robot from a URDF file and its flexibility (TOML) file: [`robot_from_urdf_files`].
    ///
    /// ```no_run
    /// let robot = flexrobot::Robot::from_urdf("my_robot.urdf", "my_robot.flex.toml")?;
    /// # Ok::<(), flexrobot::Error>(())
    /// ```
    pub fn from_urdf(urdf: impl AsRef<Path>, flex: impl AsRef<Path>) -> Result<Robot> {
        robot_from_urdf_files(urdf, flex)
    }

    /// A robot from URDF text and flexibility (TOML) text: [`robot_from_urdf_str`].
    ///
    /// ```
    /// use flexrobot::urdf::{TWO_AXIS_FLEX, TWO_AXIS_URDF};
    /// let robot = flexrobot::Robot::from_urdf_string(TWO_AXIS_URDF, TWO_AXIS_FLEX)?;
    /// assert_eq!(robot.n_joints(), 2);
    /// # Ok::<(), flexrobot::Error>(())
    /// ```
    pub fn from_urdf_string(urdf: &str, flex: &str) -> Result<Robot> {
        robot_from_urdf_str(urdf, flex)
    }

    /// The two-axis robot from its shipped URDF and flexibility file, evaluated as a
    /// serial chain: [`two_axis_from_urdf`].
    pub fn two_axis_from_urdf() -> Result<Robot> {
        two_axis_from_urdf()
    }

    /// The six-axis robot of MODEL6.md, the project's embedded six-axis default: 24
    /// states, 6 inputs, and the measurement $z = (q_m, a_s, \omega_s)$ of 6 encoders and
    /// a three-axis accelerometer and gyro at the tool centre point (12 rows).
    ///
    /// ```
    /// let robot = flexrobot::Robot::six_axis();
    /// assert_eq!((robot.n_state(), robot.n_measurement(), robot.n_task()), (24, 12, 3));
    /// ```
    pub fn six_axis() -> Robot {
        robot_from_sources(
            SIX_AXIS_URDF,
            "robots/six_axis.urdf",
            SIX_AXIS_FLEX,
            "robots/six_axis.flex.toml",
        )
        .expect("the shipped six-axis description is valid")
    }
}

/// The nominal two-axis robot of MODEL.md built from [`TWO_AXIS_URDF`] and
/// [`TWO_AXIS_FLEX`]; it equals [`Robot::two_axis_nominal`] to rounding, evaluated as a
/// [`SerialChain`].
pub fn two_axis_from_urdf() -> Result<Robot> {
    robot_from_sources(
        TWO_AXIS_URDF,
        "robots/two_axis.urdf",
        TWO_AXIS_FLEX,
        "robots/two_axis.flex.toml",
    )
}

/// A robot from a URDF text and a flexibility-file text (see the module docs).
///
/// Errors: [`Error::Urdf`] if the XML does not parse, [`Error::Toml`] if the flexibility
/// file does not parse or has unknown fields, [`Error::Description`] naming the link,
/// joint or field for everything else (tool link not found, unsupported joint type,
/// a moving link without `<inertial>`, a joint without flexibility entry or an entry
/// for a joint not in the chain, bad axis names), [`Error::InvalidParameter`] for
/// values out of range.
pub fn robot_from_urdf_str(urdf: &str, flex_toml: &str) -> Result<Robot> {
    robot_from_sources(urdf, URDF_STRING, flex_toml, FLEX_STRING)
}

/// A robot from a URDF file and a flexibility file; as [`robot_from_urdf_str`], and
/// [`Error::Io`] naming the path of a file that cannot be read.
pub fn robot_from_urdf_files(urdf: impl AsRef<Path>, flex: impl AsRef<Path>) -> Result<Robot> {
    let (urdf, flex) = (urdf.as_ref(), flex.as_ref());
    let read = |p: &Path| {
        std::fs::read_to_string(p).map_err(|source| Error::Io {
            path: p.display().to_string(),
            source,
        })
    };
    let (urdf_text, flex_text) = (read(urdf)?, read(flex)?);
    robot_from_sources(
        &urdf_text,
        &urdf.display().to_string(),
        &flex_text,
        &flex.display().to_string(),
    )
}

/// The rigid [`SerialChain`] from the root of a URDF to `tool_link`, with gravity
/// `gravity` (m/s²) along world −z.
pub fn chain_from_urdf_str(urdf: &str, tool_link: &str, gravity: f64) -> Result<SerialChain> {
    let robot = urdf_rs::read_from_string(urdf)?;
    chain_from_model(&robot, URDF_STRING, tool_link, gravity)
}

// ------------------------------------------------------------------ the flexibility file

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FlexFile {
    tool_link: String,
    task_axes: Vec<String>,
    encoder_noise_std: f64,
    #[serde(default = "default_gravity")]
    gravity: f64,
    accelerometer: SensorEntry,
    gyro: Option<SensorEntry>,
    #[serde(default)]
    joints: BTreeMap<String, JointParams>,
}

fn default_gravity() -> f64 {
    9.81
}

/// An `[accelerometer]` or `[gyro]` table. Its vectors hold exactly three numbers and
/// `rotation` exactly three rows of three (serde's arrays would drop a fourth).
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorEntry {
    #[serde(default, deserialize_with = "some_three")]
    offset: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "some_three")]
    rpy: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "some_three_by_three")]
    rotation: Option<[[f64; 3]; 3]>,
    #[serde(default, deserialize_with = "three")]
    bias: [f64; 3],
    axes: Vec<String>,
    noise_std: f64,
}

/// A list of exactly three numbers, or a serde error that says how many there were.
fn three_of<E: serde::de::Error>(v: Vec<f64>) -> std::result::Result<[f64; 3], E> {
    <[f64; 3]>::try_from(v.as_slice())
        .map_err(|_| E::custom(format!("expected 3 numbers, found {}", v.len())))
}

fn three<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<[f64; 3], D::Error> {
    three_of(serde::Deserialize::deserialize(d)?)
}

fn some_three<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<[f64; 3]>, D::Error> {
    three(d).map(Some)
}

fn some_three_by_three<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<[[f64; 3]; 3]>, D::Error> {
    let rows: Vec<Vec<f64>> = serde::Deserialize::deserialize(d)?;
    if rows.len() != 3 {
        return Err(serde::de::Error::custom(format!(
            "expected 3 rows, found {}",
            rows.len()
        )));
    }
    let mut m = [[0.0; 3]; 3];
    for (out, row) in m.iter_mut().zip(rows) {
        *out = three_of(row)?;
    }
    Ok(Some(m))
}

impl SensorEntry {
    /// The sensor's rotation from `rpy` or `rotation` (identity without either), its
    /// bias and its axes; `table` names the TOML table in errors.
    fn parse(&self, source: &str, table: &str) -> Result<(Matrix3<f64>, Vector3<f64>, Vec<usize>)> {
        let rotation = match (self.rpy, self.rotation) {
            (Some(_), Some(_)) => {
                return Err(description(
                    source,
                    format!("[{table}]: give the mounting as rpy or as rotation, not both"),
                ))
            }
            (Some(rpy), None) => rpy_matrix(rpy),
            (None, Some(rows)) => Matrix3::from_fn(|r, c| rows[r][c]),
            (None, None) => Matrix3::identity(),
        };
        let axes = parse_axes(source, &format!("{table}.axes"), &self.axes)?;
        Ok((rotation, Vector3::from(self.bias), axes))
    }
}

fn description(source_name: &str, reason: String) -> Error {
    Error::Description {
        source_name: source_name.to_string(),
        reason,
    }
}

/// `["x", "z"]` → `[0, 2]`.
fn parse_axes(source: &str, field: &str, names: &[String]) -> Result<Vec<usize>> {
    names
        .iter()
        .map(|a| match a.as_str() {
            "x" | "X" => Ok(0),
            "y" | "Y" => Ok(1),
            "z" | "Z" => Ok(2),
            other => Err(description(
                source,
                format!("{field}: axis '{other}' is not one of \"x\", \"y\", \"z\""),
            )),
        })
        .collect()
}

/// A change of one link's inertial, e.g. a heavier tool (MODEL6.md's six2): its mass and
/// inertia tensor scaled by `mass_factor` (the same shape, denser), its centre of mass
/// moved by `com_shift` (m, in the link frame: added to the `<inertial>` origin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkEdit<'a> {
    /// The URDF link's name.
    pub link: &'a str,
    /// Factor on the mass and the inertia tensor (> 0).
    pub mass_factor: f64,
    /// Shift of the centre of mass in the link frame (m).
    pub com_shift: [f64; 3],
}

/// A robot from a URDF text and a flexibility-file text, with one link's inertial
/// changed by `edit` first (see [`LinkEdit`]); errors as [`robot_from_urdf_str`] and a
/// [`Error::Description`] if the link does not exist or has no inertial.
pub fn robot_from_urdf_str_with(urdf: &str, flex: &str, edit: &LinkEdit<'_>) -> Result<Robot> {
    crate::params::check_positive(&[("link mass factor", edit.mass_factor)])?;
    let mut model = urdf_rs::read_from_string(urdf)?;
    let link = model
        .links
        .iter_mut()
        .find(|l| l.name == edit.link)
        .ok_or_else(|| description(URDF_STRING, format!("no link '{}' to edit", edit.link)))?;
    let i = &mut link.inertial;
    if i.mass.value <= 0.0 {
        return Err(description(
            URDF_STRING,
            format!("link '{}' has no inertial to edit", edit.link),
        ));
    }
    i.mass.value *= edit.mass_factor;
    for v in [
        &mut i.inertia.ixx,
        &mut i.inertia.ixy,
        &mut i.inertia.ixz,
        &mut i.inertia.iyy,
        &mut i.inertia.iyz,
        &mut i.inertia.izz,
    ] {
        *v *= edit.mass_factor;
    }
    for (x, d) in i.origin.xyz.iter_mut().zip(edit.com_shift) {
        *x += d;
    }
    robot_from_model(model, URDF_STRING, flex, FLEX_STRING)
}

fn robot_from_sources(urdf: &str, urdf_name: &str, flex: &str, flex_name: &str) -> Result<Robot> {
    robot_from_model(urdf_rs::read_from_string(urdf)?, urdf_name, flex, flex_name)
}

fn robot_from_model(
    model: urdf_rs::Robot, urdf_name: &str, flex: &str, flex_name: &str,
) -> Result<Robot> {
    let file: FlexFile = toml::from_str(flex)?;
    let chain = chain_from_model(&model, urdf_name, &file.tool_link, file.gravity)?;

    let mut joints = Vec::with_capacity(chain.dof());
    for j in chain.joints() {
        let p = file.joints.get(&j.name).ok_or_else(|| {
            description(
                flex_name,
                format!(
                    "joint '{}' has no entry in the flexibility file (add a [joints.{}] table)",
                    j.name, j.name
                ),
            )
        })?;
        p.validate(&format!("'{}'", j.name))?;
        joints.push(*p);
    }
    if let Some(extra) = file
        .joints
        .keys()
        .find(|k| !chain.joints().iter().any(|j| &j.name == *k))
    {
        return Err(description(
            flex_name,
            format!(
                "[joints.{extra}]: joint '{extra}' is not a revolute or continuous joint of \
                 the chain from the URDF root to the tool link '{}'",
                file.tool_link
            ),
        ));
    }

    let a = &file.accelerometer;
    let (rotation, bias, axes) = a.parse(flex_name, "accelerometer")?;
    let offset = Vector3::from(a.offset.unwrap_or_default());
    let accelerometer = Accelerometer {
        rotation,
        offset,
        bias,
        axes,
        noise_std: a.noise_std,
    };
    let gyro = match &file.gyro {
        Some(g) if g.offset.is_some() => {
            return Err(description(
                flex_name,
                "[gyro]: offset: a gyro has no offset (the angular velocity is the same at \
                 every point of the rigid tool)"
                    .into(),
            ))
        }
        Some(g) => {
            let (rotation, bias, axes) = g.parse(flex_name, "gyro")?;
            Some(Gyro {
                rotation,
                bias,
                axes,
                noise_std: g.noise_std,
            })
        }
        None => None,
    };
    let sensors = Sensors {
        encoder_noise_std: file.encoder_noise_std,
        accelerometer,
        gyro,
    };
    let task_axes = parse_axes(flex_name, "task_axes", &file.task_axes)?;
    Robot::new(Arm::Chain(chain), joints, sensors, task_axes)
}

/// The flexibility file `flex` (the text `robot` was loaded from with its URDF) with
/// `robot`'s joint parameters, accelerometer and gyro written into it: what an
/// identification found, as a file that [`robot_from_urdf_str`] loads with the same URDF.
/// Tables and fields the robot does not set (tool link, task axes, gravity) are kept;
/// comments are not. A sensor's mounting is written as its `rotation` matrix (an `rpy`
/// entry is dropped). Link inertias live in the URDF and are not written.
///
/// # Errors
/// [`Error::Description`] if `robot` is not a URDF chain, if a joint of the chain has no
/// table in `flex`, or if the text is not a flexibility file.
pub fn updated_flexibility_toml(flex: &str, robot: &Robot) -> Result<String> {
    let Arm::Chain(chain) = robot.arm() else {
        return Err(description(
            FLEX_STRING,
            "the robot is the closed-form two-axis arm, which has no flexibility file (load it \
             from its URDF, Robot::two_axis_from_urdf, to write one)"
                .into(),
        ));
    };
    // parsed as the loader parses it first, so that a wrong file says why
    let _: FlexFile = toml::from_str(flex)?;
    let mut doc: toml::Table = toml::from_str(flex)?;
    let bad = |reason: String| description(FLEX_STRING, reason);
    let joints = doc
        .get_mut("joints")
        .and_then(|v| v.as_table_mut())
        .ok_or_else(|| bad("no [joints] tables".into()))?;
    for (j, p) in chain.joints().iter().zip(robot.joints()) {
        let entry = joints
            .get_mut(&j.name)
            .and_then(|v| v.as_table_mut())
            .ok_or_else(|| {
                bad(format!(
                    "joint '{}' has no [joints.{}] table",
                    j.name, j.name
                ))
            })?;
        for (key, value) in [
            ("gear_ratio", p.gear_ratio),
            ("motor_inertia", p.motor_inertia),
            ("k1", p.k1),
            ("k3", p.k3),
            ("damping", p.damping),
            ("viscous_friction", p.viscous_friction),
            ("coulomb_friction", p.coulomb_friction),
            ("coulomb_smoothing", p.coulomb_smoothing),
        ] {
            entry.insert(key.into(), toml::Value::Float(value));
        }
    }
    let floats = |v: &[f64]| toml::Value::Array(v.iter().map(|&x| toml::Value::Float(x)).collect());
    let rows = |r: &Matrix3<f64>| {
        toml::Value::Array(
            (0..3)
                .map(|i| floats(&[r[(i, 0)], r[(i, 1)], r[(i, 2)]]))
                .collect(),
        )
    };
    let sensors = robot.sensors();
    let a = &sensors.accelerometer;
    let acc = doc
        .get_mut("accelerometer")
        .and_then(|v| v.as_table_mut())
        .ok_or_else(|| bad("no [accelerometer] table".into()))?;
    acc.remove("rpy");
    acc.insert("rotation".into(), rows(&a.rotation));
    acc.insert("offset".into(), floats(a.offset.as_slice()));
    acc.insert("bias".into(), floats(a.bias.as_slice()));
    if let (Some(g), Some(table)) = (
        &sensors.gyro,
        doc.get_mut("gyro").and_then(|v| v.as_table_mut()),
    ) {
        table.remove("rpy");
        table.insert("rotation".into(), rows(&g.rotation));
        table.insert("bias".into(), floats(g.bias.as_slice()));
    }
    toml::to_string(&doc).map_err(|e| bad(format!("cannot write the file: {e}")))
}

// ------------------------------------------------------------------ the URDF tree

/// $R_z(\text{yaw})\,R_y(\text{pitch})\,R_x(\text{roll})$.
fn rpy_matrix(rpy: [f64; 3]) -> Matrix3<f64> {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr);
    let ry = Matrix3::new(cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp);
    let rz = Matrix3::new(cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0);
    rz * ry * rx
}

fn pose(p: &urdf_rs::Pose) -> (Matrix3<f64>, Vector3<f64>) {
    (rpy_matrix(*p.rpy), Vector3::from(*p.xyz))
}

/// A rigid body's mass, centre of mass and inertia about it, in some frame.
#[derive(Clone, Copy)]
struct MassPart {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

/// The parallel-axis sum of `parts` (total mass > 0).
fn merge(parts: &[MassPart]) -> MassPart {
    if let [single] = parts {
        return *single;
    }
    let mass: f64 = parts.iter().map(|p| p.mass).sum();
    let com = parts
        .iter()
        .fold(Vector3::zeros(), |acc, p| acc + p.com * p.mass)
        / mass;
    let inertia = parts.iter().fold(Matrix3::zeros(), |acc, p| {
        let d = p.com - com;
        acc + p.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * p.mass
    });
    MassPart {
        mass,
        com,
        inertia: 0.5 * (inertia + inertia.transpose()),
    }
}

fn joint_type_name(t: &urdf_rs::JointType) -> &'static str {
    use urdf_rs::JointType::*;
    match t {
        Revolute => "revolute",
        Continuous => "continuous",
        Prismatic => "prismatic",
        Fixed => "fixed",
        Floating => "floating",
        Planar => "planar",
        Spherical => "spherical",
    }
}

struct Tree<'a> {
    source: &'a str,
    links: HashMap<&'a str, &'a urdf_rs::Link>,
    /// The joint whose child each link is.
    parent: HashMap<&'a str, &'a urdf_rs::Joint>,
    /// The joints whose parent each link is.
    children: HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
}

impl<'a> Tree<'a> {
    fn new(model: &'a urdf_rs::Robot, source: &'a str) -> Result<Self> {
        let mut links = HashMap::new();
        for l in &model.links {
            if links.insert(l.name.as_str(), l).is_some() {
                return Err(description(
                    source,
                    format!("link '{}' is defined twice", l.name),
                ));
            }
        }
        let mut parent = HashMap::new();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        let mut names = HashSet::new();
        for j in &model.joints {
            if !names.insert(j.name.as_str()) {
                return Err(description(
                    source,
                    format!("joint '{}' is defined twice", j.name),
                ));
            }
            for (role, link) in [("parent", &j.parent.link), ("child", &j.child.link)] {
                if !links.contains_key(link.as_str()) {
                    return Err(description(
                        source,
                        format!(
                            "joint '{}' names {role} link '{link}', which is not defined",
                            j.name
                        ),
                    ));
                }
            }
            if let Some(other) = parent.insert(j.child.link.as_str(), j) {
                return Err(description(
                    source,
                    format!(
                        "link '{}' is the child of two joints, '{}' and '{}'",
                        j.child.link, other.name, j.name
                    ),
                ));
            }
            children.entry(j.parent.link.as_str()).or_default().push(j);
        }
        Ok(Self {
            source,
            links,
            parent,
            children,
        })
    }

    /// The joints from the root to `tool`, root first, and the root link's name.
    fn path_to(&self, tool: &str) -> Result<(Vec<&'a urdf_rs::Joint>, &'a str)> {
        let Some((&tool_name, _)) = self.links.get_key_value(tool) else {
            return Err(description(
                self.source,
                format!("tool link '{tool}' is not a link of the URDF"),
            ));
        };
        let mut path = Vec::new();
        let mut link = tool_name;
        while let Some(&j) = self.parent.get(link) {
            if path.len() > self.parent.len() {
                return Err(description(
                    self.source,
                    format!("the joints above link '{tool}' form a cycle"),
                ));
            }
            path.push(j);
            link = j.parent.link.as_str();
        }
        path.reverse();
        Ok((path, link))
    }

    /// The inertial of `link` and of everything fixed to it off the path, in the frame
    /// of which (`r`, `p`) is the pose of `link`, pushed onto `parts`.
    fn collect(
        &self, link: &str, r: &Matrix3<f64>, p: &Vector3<f64>, on_path: &HashSet<&str>,
        parts: &mut Vec<MassPart>,
    ) -> Result<()> {
        let inertial = &self.links[link].inertial;
        let mass = inertial.mass.value;
        if !(mass.is_finite() && mass >= 0.0) {
            return Err(Error::InvalidParameter {
                name: format!("link '{link}' mass"),
                value: mass,
                reason: "must be finite and >= 0",
            });
        }
        if mass > 0.0 {
            let i = &inertial.inertia;
            let local = Matrix3::new(
                i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
            );
            let (ri, pi) = pose(&inertial.origin);
            // name the URDF link whose inertia is bad, before merging hides it
            ChainLink {
                name: link.to_string(),
                mass,
                com: pi,
                inertia: local,
            }
            .validate()?;
            let rot = r * ri;
            parts.push(MassPart {
                mass,
                com: p + r * pi,
                inertia: rot * local * rot.transpose(),
            });
        }
        for j in self.children.get(link).into_iter().flatten() {
            if j.joint_type == urdf_rs::JointType::Fixed && !on_path.contains(j.name.as_str()) {
                let (ro, po) = pose(&j.origin);
                self.collect(&j.child.link, &(r * ro), &(p + r * po), on_path, parts)?;
            }
        }
        Ok(())
    }
}

fn chain_from_model(
    model: &urdf_rs::Robot, source: &str, tool_link: &str, gravity: f64,
) -> Result<SerialChain> {
    let tree = Tree::new(model, source)?;
    let (path, root) = tree.path_to(tool_link)?;
    let on_path: HashSet<&str> = path.iter().map(|j| j.name.as_str()).collect();

    let mut joints = Vec::new();
    let mut bodies: Vec<(String, Vec<MassPart>)> = Vec::new();
    // pose of the current link in the frame of the last moving link (or the world)
    let (mut r, mut p) = (Matrix3::identity(), Vector3::zeros());
    for j in &path {
        let (ro, po) = pose(&j.origin);
        match j.joint_type {
            urdf_rs::JointType::Fixed => {
                p += r * po;
                r *= ro;
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                if let Some(m) = &j.mimic {
                    return Err(description(
                        source,
                        format!(
                            "joint '{}' mimics joint '{}'; mimic joints are not supported",
                            j.name, m.joint
                        ),
                    ));
                }
                let axis = Vector3::from(*j.axis.xyz);
                let norm = axis.norm();
                if !(norm.is_finite() && norm > 0.0) {
                    return Err(description(
                        source,
                        format!(
                            "joint '{}' has axis ({}, {}, {}); it must be a nonzero vector",
                            j.name, axis.x, axis.y, axis.z
                        ),
                    ));
                }
                joints.push(ChainJoint {
                    name: j.name.clone(),
                    origin_rotation: r * ro,
                    origin_translation: p + r * po,
                    axis: axis / norm,
                });
                (r, p) = (Matrix3::identity(), Vector3::zeros());
                bodies.push((j.child.link.clone(), Vec::new()));
            }
            ref other => {
                return Err(description(
                    source,
                    format!(
                        "joint '{}' is {}; only revolute and continuous joints are supported",
                        j.name,
                        joint_type_name(other)
                    ),
                ));
            }
        }
        if let Some((_, parts)) = bodies.last_mut() {
            tree.collect(&j.child.link, &r, &p, &on_path, parts)?;
        }
    }
    if joints.is_empty() {
        return Err(description(
            source,
            format!(
                "there is no revolute or continuous joint between the root link '{root}' \
                 and the tool link '{tool_link}'"
            ),
        ));
    }
    let mut links = Vec::with_capacity(bodies.len());
    for (name, parts) in bodies {
        if parts.is_empty() {
            return Err(description(
                source,
                format!(
                    "link '{name}' has no inertial (or zero mass): every link moved by a \
                     joint needs an <inertial> with mass > 0"
                ),
            ));
        }
        let m = merge(&parts);
        links.push(ChainLink {
            name,
            mass: m.mass,
            com: m.com,
            inertia: m.inertia,
        });
    }
    SerialChain::new(joints, links, r, p, gravity)
}
