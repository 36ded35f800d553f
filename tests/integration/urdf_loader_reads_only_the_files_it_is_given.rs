//! The URDF loader reads the two files it is given and nothing a URDF names: mesh files
//! of visuals and collisions (absolute paths, `package://` and `file://` URIs) and XML
//! external entities are never opened, and nothing is evaluated (issue 13, files and
//! security).
//!
//! The proof is a named pipe: opening a FIFO for reading blocks until a writer comes, so
//! a loader that opened any file the URDF names would hang on it. Each load runs on a
//! thread of its own and must finish within a deadline; a hang fails the test by name.

use flexrobot::urdf::robot_from_urdf_files;
use flexrobot::Robot;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

const TWO_AXIS_URDF: &str = include_str!("../../crates/flexrobot/robots/two_axis.urdf");
const SIX_AXIS_URDF: &str = include_str!("../../crates/flexrobot/robots/six_axis.urdf");

fn robots_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("crates/flexrobot/robots")
}

/// A fresh directory with a FIFO named `trap` in it (made by coreutils' `mkfifo`: the
/// workspace allows no `unsafe`, and std has no mkfifo).
fn dir_with_fifo(tag: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("flexrobot-urdf-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("trap");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success(), "mkfifo {} failed", fifo.display());
    (dir, fifo)
}

/// `urdf` with a visual and two collisions in every link that has an `<inertial>`: a
/// mesh at the FIFO, one at `/etc/passwd` and one behind a `package://` URI.
fn with_meshes(urdf: &str, fifo: &Path) -> String {
    let fifo = fifo.display();
    let geometry = format!(
        "<visual><geometry><mesh filename=\"{fifo}\" scale=\"1 1 1\"/></geometry></visual>\
         <collision><geometry><mesh filename=\"/etc/passwd\"/></geometry></collision>\
         <collision><geometry><mesh filename=\"package://no_such_package/meshes/link.stl\"/></geometry></collision>\
         <visual><geometry><mesh filename=\"file://{fifo}\"/></geometry></visual>\n    <inertial>"
    );
    let out = urdf.replace("<inertial>", &geometry);
    assert_ne!(
        out, urdf,
        "the URDF has links with inertials to put meshes in"
    );
    out
}

/// Loads `urdf` (written to a file beside the FIFO) with the shipped flexibility file on
/// a thread of its own; `Err` if the load has not returned within 30 s, which means it
/// blocked opening the FIFO.
fn load_within_deadline(
    dir: &Path, fifo: &Path, urdf: &str, flex: &str,
) -> Result<flexrobot::Result<Robot>, String> {
    let path = dir.join("robot.urdf");
    std::fs::write(&path, urdf).unwrap();
    let flex = robots_dir().join(flex);
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(robot_from_urdf_files(&path, &flex));
    });
    match rx.recv_timeout(Duration::from_secs(30)) {
        Ok(result) => Ok(result),
        Err(_) => {
            // let the blocked reader see end-of-file, so the thread ends
            let _ = std::fs::OpenOptions::new().write(true).open(fifo);
            Err(format!(
                "the load blocked for 30 s: it opened {}",
                fifo.display()
            ))
        }
    }
}

#[test]
fn meshes_named_by_a_urdf_are_never_opened_and_change_nothing() {
    for (tag, urdf, flex) in [
        ("two", TWO_AXIS_URDF, "two_axis.flex.toml"),
        ("six", SIX_AXIS_URDF, "six_axis.flex.toml"),
    ] {
        let (dir, fifo) = dir_with_fifo(tag);
        let robot = load_within_deadline(&dir, &fifo, &with_meshes(urdf, &fifo), flex)
            .unwrap_or_else(|e| panic!("{tag}-axis URDF with meshes: {e}"))
            .unwrap_or_else(|e| panic!("{tag}-axis URDF with meshes does not load: {e}"));
        let plain = robot_from_urdf_files(
            robots_dir().join(format!("{tag}_axis.urdf")),
            robots_dir().join(flex),
        )
        .unwrap();
        assert_eq!(
            robot, plain,
            "{tag}-axis: meshes changed the robot's kinematics or inertia"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn an_external_xml_entity_is_not_resolved() {
    let (dir, fifo) = dir_with_fifo("entity");
    let doctype = format!(
        "<!DOCTYPE robot [ <!ENTITY trap SYSTEM \"file://{0}\"> <!ENTITY pw SYSTEM \"{0}\"> ]>\n<robot ",
        fifo.display()
    );
    // the entity both declared and used: in a link name that the flexibility file does
    // not know, so even a parser that expanded it to nothing could not load the robot
    let urdf = TWO_AXIS_URDF.replacen("<robot ", &doctype, 1).replacen(
        "<inertial>",
        "<visual name=\"&trap;&pw;\"><geometry><box size=\"0.1 0.1 0.1\"/></geometry></visual>\n    <inertial>",
        1,
    );
    assert!(urdf.contains("<!DOCTYPE robot"), "the doctype went in");
    match load_within_deadline(&dir, &fifo, &urdf, "two_axis.flex.toml") {
        Err(hang) => panic!("{hang}"),
        // refusing the entity is fine; loading without it is too, as long as nothing
        // was read (the deadline) and the robot is the one the URDF describes
        // (the parser today refuses the undefined-to-it entity: "Malformed XML")
        Ok(Err(e)) => assert!(e.to_string().contains("could not be parsed"), "{e}"),
        Ok(Ok(robot)) => assert_eq!(robot, Robot::two_axis_from_urdf().unwrap()),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
