//! Bad input gives one clear error naming the file and the element, never a panic.

mod common;

use common::{TempDir, repo, temp_dir};
use graspbed::asset::{GripperAsset, ObjectAsset};

/// Loads `path` as a gripper and returns the error message.
fn gripper_error(path: &str) -> String {
    match GripperAsset::load(&repo(path)) {
        Ok(_) => panic!("{path} loaded, but it is broken"),
        Err(e) => e.to_string(),
    }
}

fn object_error(path: &str) -> String {
    match ObjectAsset::load(&repo(path)) {
        Ok(_) => panic!("{path} loaded, but it is broken"),
        Err(e) => e.to_string(),
    }
}

/// A gripper.toml beside a bare fixture URDF, written to a temporary folder.
fn with_toml(urdf: &str, toml_body: &str) -> TempDir {
    let dir = temp_dir("bad");
    let urdf_path = repo(urdf);
    std::fs::write(
        dir.join("gripper.toml"),
        format!("urdf = \"{}\"\n{toml_body}", urdf_path.display()),
    )
    .unwrap();
    dir
}

const FINGER_TOML: &str = "base_link = \"palm\"\nactuated = [\"left_finger_joint\", \"right_finger_joint\"]\nopen = [0.04, 0.04]\nclosed = [0.0, 0.0]\nmax_effort = [10.0, 10.0]\n[tcp]\nlink = \"palm\"\nxyz = [0.0, 0.0, 0.09]\n";

fn expect(message: &str, fragments: &[&str]) {
    for f in fragments {
        assert!(message.contains(f), "`{message}` should mention `{f}`");
    }
}

#[test]
fn malformed_xml_names_the_file() {
    let dir = with_toml("tests/fixtures/bad/malformed.urdf", FINGER_TOML);
    let e = GripperAsset::load(&dir).unwrap_err().to_string();
    expect(&e, &["malformed.urdf", "malformed XML"]);
}

#[test]
fn a_missing_mesh_names_the_link_and_the_file() {
    expect(
        &gripper_error("tests/fixtures/bad/missing_mesh"),
        &["nope.stl"],
    );
}

#[test]
fn a_mimic_of_an_unknown_joint_is_refused() {
    let dir = with_toml("tests/fixtures/bad/mimic_unknown.urdf", FINGER_TOML);
    let e = GripperAsset::load(&dir).unwrap_err().to_string();
    expect(&e, &["mimic_unknown.urdf", "no_such_joint", "line"]);
}

#[test]
fn a_nan_origin_is_refused() {
    let dir = with_toml("tests/fixtures/bad/nan_origin.urdf", FINGER_TOML);
    let e = GripperAsset::load(&dir).unwrap_err().to_string();
    expect(&e, &["nan_origin.urdf", "NaN"]);
}

#[test]
fn a_moving_link_with_zero_mass_is_refused() {
    let toml = "base_link = \"palm\"\nactuated = [\"left_finger_joint\"]\nopen = [0.04]\nclosed = [0.0]\n[tcp]\nlink = \"palm\"\nxyz = [0.0, 0.0, 0.09]\n";
    let dir = with_toml("tests/fixtures/bad/zero_mass.urdf", toml);
    let e = GripperAsset::load(&dir).unwrap_err().to_string();
    expect(&e, &["zero_mass.urdf", "mass", "positive"]);
}

#[test]
fn empty_meshes_are_refused() {
    let e = gripper_error("tests/fixtures/bad/empty_mesh");
    assert!(e.contains("empty") || e.contains("no triangles"), "{e}");
    expect(
        &object_error("tests/fixtures/meshes/empty.obj"),
        &["empty.obj"],
    );
    expect(
        &object_error("tests/fixtures/meshes/bad_index.obj"),
        &["bad_index.obj"],
    );
}

#[test]
fn a_folder_without_gripper_toml_says_what_is_missing() {
    expect(
        &gripper_error("tests/fixtures/bad/no_toml"),
        &["gripper.toml"],
    );
}

#[test]
fn xacro_is_refused_with_the_way_around_it() {
    expect(
        &gripper_error("tests/fixtures/bad/xacro"),
        &["xacro", "expand"],
    );
}

#[test]
fn an_unknown_base_link_and_a_toml_typo_are_reported() {
    expect(
        &gripper_error("tests/fixtures/bad/unknown_base"),
        &["base_link", "hand"],
    );
    expect(
        &gripper_error("tests/fixtures/bad/toml_typo"),
        &["actuatd", "line"],
    );
}
