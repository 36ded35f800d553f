//! A bad robot description gives an error that names the offending joint, link, field
//! or file.

use flexrobot::arm::{ChainJoint, ChainLink};
use flexrobot::urdf::{
    chain_from_urdf_str, robot_from_urdf_files, robot_from_urdf_str, TWO_AXIS_FLEX, TWO_AXIS_URDF,
};
use flexrobot::{Error, SerialChain};
use nalgebra::{Matrix3, Vector3};
use std::path::PathBuf;

use crate::common::edit;

/// A `Description` error whose reason contains every one of `needles`; returns it.
fn expect_description(r: flexrobot::Result<impl std::fmt::Debug>, needles: &[&str]) -> String {
    match r {
        Err(e @ Error::Description { .. }) => {
            let msg = e.to_string();
            for n in needles {
                assert!(msg.contains(n), "{msg:?} does not mention {n:?}");
            }
            msg
        }
        other => panic!("expected a Description error mentioning {needles:?}, got {other:?}"),
    }
}

fn expect_message(msg: String, needles: &[&str]) {
    for n in needles {
        assert!(msg.contains(n), "{msg:?} does not mention {n:?}");
    }
}

const LINK2_INERTIAL: &str = r#"    <inertial>
      <origin xyz="0.70 0 0" rpy="0 0 0"/>
      <mass value="80"/>
      <inertia ixx="1.2" ixy="0" ixz="0" iyy="15.0" iyz="0" izz="15.0"/>
    </inertial>
"#;

#[test]
fn the_shipped_description_loads() {
    let robot = robot_from_urdf_str(TWO_AXIS_URDF, TWO_AXIS_FLEX).unwrap();
    assert_eq!(robot.n_joints(), 2);
}

#[test]
fn xml_that_does_not_parse_is_a_urdf_error() {
    let bad = edit(TWO_AXIS_URDF, "</robot>", "");
    let bad = edit(&bad, "<link name=\"tool\"/>", "<link name=\"tool\">");
    match robot_from_urdf_str(&bad, TWO_AXIS_FLEX) {
        Err(e @ Error::Urdf(_)) => expect_message(e.to_string(), &["URDF"]),
        other => panic!("expected Error::Urdf, got {other:?}"),
    }
    assert!(matches!(
        chain_from_urdf_str("<robot name='x'><link", "tool", 9.81),
        Err(Error::Urdf(_))
    ));
}

#[test]
fn a_missing_tool_link_is_named() {
    let flex = edit(
        TWO_AXIS_FLEX,
        "tool_link = \"tool\"",
        "tool_link = \"flange\"",
    );
    expect_description(
        robot_from_urdf_str(TWO_AXIS_URDF, &flex),
        &["tool link 'flange'", "<urdf string>"],
    );
    expect_description(
        chain_from_urdf_str(TWO_AXIS_URDF, "gripper", 9.81),
        &["tool link 'gripper'"],
    );
}

#[test]
fn unsupported_joint_types_are_named() {
    for kind in ["prismatic", "planar", "floating"] {
        let urdf = edit(
            TWO_AXIS_URDF,
            r#"name="joint2" type="revolute""#,
            &format!(r#"name="joint2" type="{kind}""#),
        );
        expect_description(
            robot_from_urdf_str(&urdf, TWO_AXIS_FLEX),
            &[&format!(
                "joint 'joint2' is {kind}; only revolute and continuous joints are supported"
            )],
        );
    }
    // continuous is fine
    let urdf = edit(
        TWO_AXIS_URDF,
        r#"name="joint2" type="revolute""#,
        r#"name="joint2" type="continuous""#,
    );
    robot_from_urdf_str(&urdf, TWO_AXIS_FLEX).unwrap();
}

#[test]
fn a_link_without_inertial_is_named() {
    // no <inertial> at all, or one of zero mass
    for (from, to) in [
        (LINK2_INERTIAL, ""),
        (r#"<mass value="80"/>"#, r#"<mass value="0"/>"#),
    ] {
        let urdf = edit(TWO_AXIS_URDF, from, to);
        expect_description(
            robot_from_urdf_str(&urdf, TWO_AXIS_FLEX),
            &["link 'link2' has no inertial"],
        );
    }
    // a negative mass is a bad parameter of that link
    let urdf = edit(
        TWO_AXIS_URDF,
        r#"<mass value="80"/>"#,
        r#"<mass value="-80"/>"#,
    );
    match robot_from_urdf_str(&urdf, TWO_AXIS_FLEX) {
        Err(e @ Error::InvalidParameter { .. }) => expect_message(e.to_string(), &["link 'link2'"]),
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

#[test]
fn a_bad_inertia_is_named() {
    let urdf = edit(TWO_AXIS_URDF, r#"ixx="1.2""#, r#"ixx="-30""#);
    match robot_from_urdf_str(&urdf, TWO_AXIS_FLEX) {
        Err(e @ Error::InvalidParameter { .. }) => expect_message(
            e.to_string(),
            &["link 'link2' inertia", "positive semi-definite"],
        ),
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

#[test]
fn a_zero_axis_is_named() {
    let urdf = edit(
        TWO_AXIS_URDF,
        r#"<axis xyz="0 1 0"/>"#,
        r#"<axis xyz="0 0 0"/>"#,
    );
    expect_description(
        robot_from_urdf_str(&urdf, TWO_AXIS_FLEX),
        &["joint 'joint1' has axis"],
    );
}

#[test]
fn a_chain_without_movable_joints_is_rejected() {
    expect_description(
        chain_from_urdf_str(TWO_AXIS_URDF, "base_link", 9.81),
        &["no revolute or continuous joint", "'base_link'"],
    );
}

#[test]
fn a_joint_missing_from_the_flexibility_file_is_named() {
    let start = TWO_AXIS_FLEX.find("[joints.joint2]").unwrap();
    let flex = &TWO_AXIS_FLEX[..start];
    let msg = expect_description(
        robot_from_urdf_str(TWO_AXIS_URDF, flex),
        &["joint 'joint2' has no entry in the flexibility file"],
    );
    expect_message(msg, &["<flexibility string>"]);
}

#[test]
fn a_flexibility_entry_for_a_joint_not_in_the_chain_is_named() {
    // joint2's entry once more under another name: one the URDF lacks, and a fixed
    // joint of the URDF, which is not a chain joint either
    let joint2 = &TWO_AXIS_FLEX[TWO_AXIS_FLEX.find("[joints.joint2]").unwrap()..];
    for name in ["joint3", "tool_joint"] {
        let extra = format!("{TWO_AXIS_FLEX}\n{}", joint2.replace("joint2", name));
        expect_description(
            robot_from_urdf_str(TWO_AXIS_URDF, &extra),
            &[&format!("joint '{name}'")],
        );
    }
}

#[test]
fn toml_that_does_not_parse_is_a_toml_error() {
    let bad = edit(TWO_AXIS_FLEX, "k1 = 7.0e5", "k1 = = 7.0e5");
    assert!(matches!(
        robot_from_urdf_str(TWO_AXIS_URDF, &bad),
        Err(Error::Toml(_))
    ));
    // a required field missing
    let bad = edit(TWO_AXIS_FLEX, "encoder_noise_std = 1e-6", "");
    match robot_from_urdf_str(TWO_AXIS_URDF, &bad) {
        Err(e @ Error::Toml(_)) => expect_message(e.to_string(), &["encoder_noise_std"]),
        other => panic!("expected Error::Toml, got {other:?}"),
    }
}

#[test]
fn unknown_fields_are_named() {
    for (from, to, field) in [
        ("k1 = 3.5e5", "k1 = 3.5e5\nk2 = 1.0", "k2"),
        ("noise_std = 0.05", "noise_std = 0.05\nscale = 1.0", "scale"),
        (
            "gravity = 9.81",
            "gravity = 9.81\ngravity_dir = 1.0",
            "gravity_dir",
        ),
    ] {
        let bad = edit(TWO_AXIS_FLEX, from, to);
        match robot_from_urdf_str(TWO_AXIS_URDF, &bad) {
            Err(e @ Error::Toml(_)) => expect_message(e.to_string(), &["unknown field", field]),
            other => panic!("expected Error::Toml for {field}, got {other:?}"),
        }
    }
}

#[test]
fn sensor_vectors_of_other_than_three_numbers_are_refused() {
    use flexrobot::urdf::{SIX_AXIS_FLEX, SIX_AXIS_URDF};
    // serde's arrays took the first three of four and dropped the rest
    let two = (TWO_AXIS_URDF, TWO_AXIS_FLEX);
    for ((urdf, flex), from, to, found) in [
        (
            two,
            "offset = [0.0, 0.0, 0.0]  # position",
            "offset = [0.01, 0.02, 0.03, 9.0]  # position",
            "expected 3 numbers, found 4",
        ),
        (
            two,
            "bias = [0.0, 0.0, 0.0]    # in sensor axes (m/s^2)",
            "bias = [0.1, 0.2]    # in sensor axes (m/s^2)",
            "expected 3 numbers, found 2",
        ),
        (
            two,
            "rpy = [0.0, 0.0, 0.0]     # sensor axes in the tool frame, R",
            "rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [7.0, 7.0, 7.0]]\n# R",
            "expected 3 rows, found 4",
        ),
        (
            two,
            "rpy = [0.0, 0.0, 0.0]     # sensor axes in the tool frame, R",
            "rotation = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n# R",
            "expected 3 numbers, found 4",
        ),
        // the gyro's table, of the same kind
        (
            (SIX_AXIS_URDF, SIX_AXIS_FLEX),
            "bias = [0.0, 0.0, 0.0]    # in sensor axes (rad/s)",
            "bias = [0.1, 0.2, 0.3, 0.4]    # in sensor axes (rad/s)",
            "expected 3 numbers, found 4",
        ),
    ] {
        let bad = edit(flex, from, to);
        let line = to.split(['#', '\n']).next().unwrap().trim();
        match robot_from_urdf_str(urdf, &bad) {
            // the message shows the line of the file, with the vector underlined
            Err(e @ Error::Toml(_)) => expect_message(e.to_string(), &[found, "at line ", line]),
            other => panic!("expected Error::Toml ({found}), got {other:?}"),
        }
    }
}

#[test]
fn repeated_task_axes_are_refused() {
    let bad = edit(
        TWO_AXIS_FLEX,
        r#"task_axes = ["x", "z"]"#,
        r#"task_axes = ["x", "x"]"#,
    );
    match robot_from_urdf_str(TWO_AXIS_URDF, &bad) {
        Err(Error::InvalidSetting {
            name: "task_axes",
            reason,
        }) => {
            assert_eq!(reason, "[0, 0]: axis 0 is repeated")
        }
        other => panic!("expected the repeated axis, got {other:?}"),
    }
}

#[test]
fn bad_axis_names_are_named() {
    for (from, to, field, name) in [
        (
            r#"task_axes = ["x", "z"]"#,
            r#"task_axes = ["x", "w"]"#,
            "task_axes",
            "'w'",
        ),
        (
            r#"axes = ["x", "z"] "#,
            r#"axes = ["x", "up"] "#,
            "accelerometer.axes",
            "'up'",
        ),
    ] {
        let bad = edit(TWO_AXIS_FLEX, from, to);
        expect_description(robot_from_urdf_str(TWO_AXIS_URDF, &bad), &[field, name]);
    }
}

/// Finite but beyond any robot: a mass, inertia or length near the range of `f64`
/// loaded and overflowed the dynamics into NaN (a URDF mass of 1e308, found by the fuzz
/// suite); now each is refused at the door, naming the link or joint.
#[test]
fn absurd_masses_inertias_and_lengths_name_the_link() {
    for (from, to, needle) in [
        (
            "<mass value=\"80\"/>",
            "<mass value=\"1e308\"/>",
            "link 'link2' mass",
        ),
        (
            "<mass value=\"80\"/>",
            "<mass value=\"2e6\"/>",
            "at most 1e6 kg",
        ),
        ("ixx=\"1.2\"", "ixx=\"1e300\"", "link 'link2' inertia"),
        (
            "<origin xyz=\"0.70 0 0\"",
            "<origin xyz=\"7e3 0 0\"",
            "link 'link2' centre of mass",
        ),
    ] {
        let urdf = edit(TWO_AXIS_URDF, from, to);
        match robot_from_urdf_str(&urdf, TWO_AXIS_FLEX) {
            Err(e @ Error::InvalidParameter { .. }) => expect_message(e.to_string(), &[needle]),
            other => panic!("{to}: expected InvalidParameter naming {needle:?}, got {other:?}"),
        }
    }
    // the nominal values sit far inside the limits
    assert!(robot_from_urdf_str(TWO_AXIS_URDF, TWO_AXIS_FLEX).is_ok());
}

#[test]
fn out_of_range_flexibility_values_name_the_joint() {
    let bad = edit(TWO_AXIS_FLEX, "k1 = 3.5e5", "k1 = -3.5e5");
    match robot_from_urdf_str(TWO_AXIS_URDF, &bad) {
        Err(e @ Error::InvalidParameter { .. }) => {
            expect_message(e.to_string(), &["joint 'joint2' k1"])
        }
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

fn robots_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("crates/flexrobot/robots")
}

#[test]
fn files_load_and_file_errors_name_the_path() {
    let dir = robots_dir();
    let robot =
        robot_from_urdf_files(dir.join("two_axis.urdf"), dir.join("two_axis.flex.toml")).unwrap();
    assert_eq!(
        robot,
        robot_from_urdf_str(TWO_AXIS_URDF, TWO_AXIS_FLEX).unwrap()
    );

    let missing = dir.join("no_such_robot.urdf");
    match robot_from_urdf_files(&missing, dir.join("two_axis.flex.toml")) {
        Err(e @ Error::Io { .. }) => expect_message(e.to_string(), &["no_such_robot.urdf"]),
        other => panic!("expected Error::Io, got {other:?}"),
    }

    // a description error from a file names that file
    let tmp = std::env::temp_dir().join(format!("flexrobot-urdf-errors-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let flex = tmp.join("partial.flex.toml");
    let start = TWO_AXIS_FLEX.find("[joints.joint2]").unwrap();
    std::fs::write(&flex, &TWO_AXIS_FLEX[..start]).unwrap();
    let r = robot_from_urdf_files(dir.join("two_axis.urdf"), &flex);
    std::fs::remove_dir_all(&tmp).unwrap();
    expect_description(r, &["partial.flex.toml", "joint 'joint2' has no entry"]);
}

fn link(name: &str, mass: f64) -> ChainLink {
    ChainLink {
        name: name.into(),
        mass,
        com: Vector3::new(0.1, 0.0, 0.0),
        inertia: Matrix3::identity(),
    }
}

fn joint(name: &str, axis: Vector3<f64>) -> ChainJoint {
    ChainJoint {
        name: name.into(),
        origin_rotation: Matrix3::identity(),
        origin_translation: Vector3::zeros(),
        axis,
    }
}

fn build(joints: Vec<ChainJoint>, links: Vec<ChainLink>) -> flexrobot::Result<SerialChain> {
    SerialChain::new(joints, links, Matrix3::identity(), Vector3::zeros(), 9.81)
}

#[test]
fn serial_chain_parameters_name_the_joint_or_link() {
    let ok = || {
        (
            vec![joint("a", Vector3::z()), joint("b", Vector3::y())],
            vec![link("la", 1.0), link("lb", 2.0)],
        )
    };
    let (j, l) = ok();
    build(j, l).unwrap();

    let (j, mut l) = ok();
    l[1].mass = 0.0;
    expect_message(build(j, l).unwrap_err().to_string(), &["link 'lb' mass"]);

    let (mut j, l) = ok();
    j[0].axis = Vector3::new(0.0, 0.0, 2.0);
    expect_message(build(j, l).unwrap_err().to_string(), &["joint 'a' axis"]);

    let (mut j, l) = ok();
    j[1].origin_rotation = Matrix3::identity() * 2.0;
    expect_message(
        build(j, l).unwrap_err().to_string(),
        &["joint 'b' origin rotation"],
    );

    let (j, mut l) = ok();
    l[0].inertia[(0, 1)] = 0.5;
    expect_message(
        build(j, l).unwrap_err().to_string(),
        &["link 'la' inertia", "symmetric"],
    );

    let (j, mut l) = ok();
    l[0].com.x = f64::NAN;
    expect_message(
        build(j, l).unwrap_err().to_string(),
        &["link 'la' centre of mass"],
    );

    let (j, mut l) = ok();
    l.pop();
    expect_description(build(j, l), &["2 joints and 1 links"]);
    expect_description(build(vec![], vec![]), &["0 joints"]);

    let (j, l) = ok();
    let chain = build(j, l).unwrap();
    assert!(chain.scale_link_mass(2, 1.05).is_err());
    assert!(chain.scale_link_mass(0, -1.0).is_err());
    let heavier = chain.scale_link_mass(1, 1.05).unwrap();
    assert_eq!(heavier.links()[1].mass, 2.0 * 1.05);
    assert_eq!(heavier.links()[1].inertia, Matrix3::identity() * 1.05);
}

// -- mutated descriptions: a robot or an error, never a panic ---------------------------

mod mutated {
    use flexrobot::urdf::{
        chain_from_urdf_str, robot_from_urdf_str, robot_from_urdf_str_with,
        updated_flexibility_toml, LinkEdit, SIX_AXIS_FLEX, SIX_AXIS_URDF, TWO_AXIS_FLEX,
        TWO_AXIS_URDF,
    };
    use flexrobot::Robot;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    /// What an edit puts in place of a number.
    const NUMBERS: &[&str] = &[
        "nan",
        "inf",
        "-inf",
        "1e308",
        "1e309",
        "-1",
        "0",
        "-0",
        "5e-324",
        "1e-300",
        "abc",
        "",
        "1e6",
        "3",
        "99999999999999999999",
        "0x10",
        "1_000",
        "1 2",
        "+",
        ".",
    ];
    /// What an edit puts in place of a word (a tag, an attribute, a key, a name).
    const WORDS: &[&str] = &[
        "x",
        "joint1",
        "joint2",
        "link2",
        "tool",
        "revolute",
        "fixed",
        "continuous",
        "true",
        "name",
        "",
        "k1",
        "axes",
        "joints",
        "robot",
        "inertial",
        "mass",
    ];
    /// Characters an edit inserts.
    const MARKS: &[&str] = &[
        "<", ">", "\"", "'", "=", "[", "]", "\n", "\0", "é", "<!--", "&amp;", "#", ",", "{", "}",
    ];

    /// One edit at a fraction of the text's length.
    #[derive(Clone, Debug)]
    enum Edit {
        Delete(f64, usize),
        Duplicate(f64, usize),
        Insert(f64, &'static str),
        Number(f64, &'static str),
        Word(f64, &'static str),
        Truncate(f64),
    }

    fn edit() -> impl Strategy<Value = Edit> {
        let at = 0.0..1.0f64;
        prop_oneof![
            1 => (at.clone(), 1..80usize).prop_map(|(f, n)| Edit::Delete(f, n)),
            1 => (at.clone(), 1..80usize).prop_map(|(f, n)| Edit::Duplicate(f, n)),
            1 => (at.clone(), prop::sample::select(MARKS)).prop_map(|(f, s)| Edit::Insert(f, s)),
            3 => (at.clone(), prop::sample::select(NUMBERS)).prop_map(|(f, s)| Edit::Number(f, s)),
            2 => (at.clone(), prop::sample::select(WORDS)).prop_map(|(f, s)| Edit::Word(f, s)),
            1 => (at).prop_map(Edit::Truncate),
        ]
    }

    /// The char boundary at or before fraction `f` of `text`.
    fn boundary(text: &str, f: f64) -> usize {
        let mut i = ((text.len() as f64) * f) as usize;
        while !text.is_char_boundary(i) {
            i -= 1;
        }
        i
    }

    /// The `(start, end)` of the `pattern`-like token (number or word) at or after `i`.
    fn token(text: &str, i: usize, digit: bool) -> Option<(usize, usize)> {
        let is = |c: char| {
            if digit {
                c.is_ascii_digit() || ".eE+-".contains(c)
            } else {
                c.is_ascii_alphabetic() || c == '_'
            }
        };
        let start = text[i..].find(|c: char| if digit { c.is_ascii_digit() } else { is(c) })? + i;
        let len = text[start..]
            .find(|c: char| !is(c))
            .unwrap_or(text.len() - start);
        Some((start, start + len))
    }

    fn apply(text: &str, e: &Edit) -> String {
        let cut = |f: f64| boundary(text, f);
        match *e {
            Edit::Delete(f, n) => {
                let (i, j) = (
                    cut(f),
                    boundary(text, ((cut(f) + n) as f64 / text.len() as f64).min(1.0)),
                );
                format!("{}{}", &text[..i], &text[j.max(i)..])
            }
            Edit::Duplicate(f, n) => {
                let (i, j) = (
                    cut(f),
                    boundary(text, ((cut(f) + n) as f64 / text.len() as f64).min(1.0)),
                );
                let j = j.max(i);
                format!("{}{}{}", &text[..j], &text[i..j], &text[j..])
            }
            Edit::Insert(f, s) => format!("{}{s}{}", &text[..cut(f)], &text[cut(f)..]),
            Edit::Number(f, s) | Edit::Word(f, s) => {
                match token(text, cut(f), matches!(e, Edit::Number(..))) {
                    Some((i, j)) => format!("{}{s}{}", &text[..i], &text[j..]),
                    None => text.to_string(),
                }
            }
            Edit::Truncate(f) => text[..cut(f)].to_string(),
        }
    }

    /// A robot that was made is usable: its model at a pose gives numbers or errors.
    fn exercise(robot: &Robot) {
        let mut d = robot.new_data();
        let n = robot.n_joints();
        assert!(n >= 1 && robot.n_state() == 4 * n);
        let (mut x, mut u) = (vec![0.0; robot.n_state()], vec![0.0; n]);
        if robot
            .static_equilibrium(&mut d, &vec![0.3; n], &mut x, &mut u)
            .is_ok()
        {
            let mut xdot = vec![0.0; robot.n_state()];
            let mut z = vec![0.0; robot.n_measurement()];
            let mut p = vec![0.0; robot.n_task()];
            let _ = robot.dynamics(&mut d, &x, &u, None, &mut xdot);
            let _ = robot.measurement(&mut d, &x, &u, &mut z);
            let _ = robot.tool_position(&mut d, &x[..n], &mut p);
            let _ = robot.modes(&x[..n]);
        }
    }

    proptest! {
        #![proptest_config(Config { cases: 192, rng_seed: RngSeed::Fixed(13), ..Config::default() })]

        #[test]
        fn mutated_descriptions_load_or_give_errors(
            six in any::<bool>(),
            urdf_edits in prop::collection::vec(edit(), 0..4),
            flex_edits in prop::collection::vec(edit(), 0..4),
        ) {
            let (urdf, flex) = if six { (SIX_AXIS_URDF, SIX_AXIS_FLEX) } else { (TWO_AXIS_URDF, TWO_AXIS_FLEX) };
            let urdf = urdf_edits.iter().fold(urdf.to_string(), |t, e| apply(&t, e));
            let flex = flex_edits.iter().fold(flex.to_string(), |t, e| apply(&t, e));
            if let Ok(robot) = robot_from_urdf_str(&urdf, &flex) {
                exercise(&robot);
                let _ = updated_flexibility_toml(&flex, &robot);
            }
            let _ = chain_from_urdf_str(&urdf, "tool", 9.81);
            let edit = LinkEdit { link: "link2", mass_factor: 1.1, com_shift: [0.01, 0.0, 0.0] };
            if let Ok(robot) = robot_from_urdf_str_with(&urdf, &flex, &edit) {
                exercise(&robot);
            }
        }
    }
}
