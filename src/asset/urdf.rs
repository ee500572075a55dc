//! Reading URDF files with urdf-rs, plus what urdf-rs leaves to its users: where each link
//! and joint sits in the file (for error messages), which links really declare an
//! `<inertial>`, resolving `package://`, `file://`, relative and `../` mesh paths without
//! ROS, and refusing xacro and non-finite numbers with a clear message.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use super::error::{AssetError, read_text};

/// What the file says about a link's mass, beyond urdf-rs's defaults (which read a missing
/// `<inertial>` as mass 0).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InertialPresence {
    /// The link has an `<inertial>` element.
    pub inertial: bool,
    /// ... with a `<mass>`.
    pub mass: bool,
    /// ... with an `<inertia>`.
    pub inertia: bool,
}

/// A parsed URDF with the source information graspbed reports errors against.
#[derive(Clone, Debug)]
pub struct UrdfDocument {
    /// The file.
    pub path: PathBuf,
    /// The robot as urdf-rs reads it.
    pub robot: urdf_rs::Robot,
    /// Per link name: which inertial elements the file declares.
    pub inertials: HashMap<String, InertialPresence>,
    /// Per link or joint name (`link 'hand'`, `joint 'j1'`): its line in the file.
    pub lines: HashMap<String, u32>,
    /// What was read but left out (tool-specific extension elements), in words.
    pub warnings: Vec<String>,
}

impl UrdfDocument {
    /// Reads and checks a URDF file.
    pub fn read(path: &Path) -> Result<UrdfDocument, AssetError> {
        let lower = path.to_string_lossy().to_ascii_lowercase();
        if lower.ends_with(".xacro") {
            return Err(xacro_error(path));
        }
        let raw = read_text(path)?;
        if raw.contains("<xacro:") {
            return Err(xacro_error(path));
        }
        let (text, ignored) = without_undeclared_prefixes(&raw)
            .map_err(|e| AssetError::parse(path, format!("malformed XML: {e}")))?;
        let doc = roxmltree::Document::parse(&text)
            .map_err(|e| AssetError::parse(path, format!("malformed XML: {e}")))?;
        let root = doc.root_element();
        if root.tag_name().name() != "robot" {
            return Err(AssetError::invalid(
                path,
                format!("<{}>", root.tag_name().name()),
                "the root element of a URDF must be <robot>",
            ));
        }
        if root.descendants().any(|n| {
            n.tag_name()
                .namespace()
                .is_some_and(|ns| ns.contains("xacro"))
                && n.is_element()
        }) {
            return Err(xacro_error(path));
        }

        let mut inertials = HashMap::new();
        let mut lines = HashMap::new();
        // urdf-rs requires <mass> and <inertia> inside <inertial>; insert neutral ones where
        // the file omits them (and remember that it did) so such links still load.
        let mut insertions: Vec<(usize, &str)> = Vec::new();
        for node in root.children().filter(|n| n.is_element()) {
            let kind = node.tag_name().name();
            if kind != "link" && kind != "joint" {
                continue;
            }
            let name = node.attribute("name").unwrap_or_default().to_string();
            let line = doc.text_pos_at(node.range().start).row;
            lines.insert(format!("{kind} '{name}'"), line);
            if kind == "link" {
                let mut presence = InertialPresence::default();
                if let Some(inertial) = node.children().find(|c| c.has_tag_name("inertial")) {
                    presence.inertial = true;
                    presence.mass = inertial.children().any(|c| c.has_tag_name("mass"));
                    presence.inertia = inertial.children().any(|c| c.has_tag_name("inertia"));
                    let at = closing_tag_start(&text, inertial.range());
                    if !presence.mass {
                        insertions.push((at, r#"<mass value="0"/>"#));
                    }
                    if !presence.inertia {
                        insertions.push((
                            at,
                            r#"<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#,
                        ));
                    }
                }
                inertials.insert(name, presence);
            }
        }
        let mut patched = text.clone();
        insertions.sort_by_key(|(at, _)| std::cmp::Reverse(*at));
        for (at, snippet) in insertions {
            patched.insert_str(at, snippet);
        }
        let robot = urdf_rs::read_from_string(&patched)
            .map_err(|e| AssetError::parse(path, format!("URDF: {e}")))?;
        let warnings = if ignored.is_empty() {
            Vec::new()
        } else {
            vec![format!(
                "ignored tool-specific elements with an undeclared namespace prefix: {}",
                ignored.join(", ")
            )]
        };
        let document = UrdfDocument {
            path: path.to_path_buf(),
            robot,
            inertials,
            lines,
            warnings,
        };
        document.check_finite()?;
        document.check_references()?;
        Ok(document)
    }

    /// `link 'x' (line 12)`: how errors name an element.
    pub fn element(&self, kind: &str, name: &str) -> String {
        let key = format!("{kind} '{name}'");
        match self.lines.get(&key) {
            Some(line) => format!("{key} (line {line})"),
            None => key,
        }
    }

    /// Joints name links that exist; mimics name joints that exist (urdf-rs checks neither).
    fn check_references(&self) -> Result<(), AssetError> {
        let links: std::collections::HashSet<&str> =
            self.robot.links.iter().map(|l| l.name.as_str()).collect();
        let joints: std::collections::HashSet<&str> =
            self.robot.joints.iter().map(|j| j.name.as_str()).collect();
        for j in &self.robot.joints {
            for link in [&j.parent.link, &j.child.link] {
                if !links.contains(link.as_str()) {
                    return Err(AssetError::invalid(
                        &self.path,
                        self.element("joint", &j.name),
                        format!("names link `{link}`, which does not exist"),
                    ));
                }
            }
            if let Some(m) = &j.mimic
                && !joints.contains(m.joint.as_str())
            {
                return Err(AssetError::invalid(
                    &self.path,
                    self.element("joint", &j.name),
                    format!("<mimic joint=\"{}\">: no joint of that name", m.joint),
                ));
            }
        }
        Ok(())
    }

    /// Every origin, axis, limit, mass, inertia and geometry number must be finite.
    fn check_finite(&self) -> Result<(), AssetError> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let bad = |kind: &str, name: &str, what: &str| {
            AssetError::invalid(
                &self.path,
                self.element(kind, name),
                format!("{what} is NaN or infinite"),
            )
        };
        for l in &self.robot.links {
            let i = &l.inertial;
            if !finite(&[*i.origin.xyz, *i.origin.rpy].concat()) {
                return Err(bad("link", &l.name, "<inertial><origin>"));
            }
            let m = &i.inertia;
            if !finite(&[i.mass.value, m.ixx, m.ixy, m.ixz, m.iyy, m.iyz, m.izz]) {
                return Err(bad("link", &l.name, "<inertial> mass or inertia"));
            }
            for c in &l.collision {
                if !finite(&[*c.origin.xyz, *c.origin.rpy].concat()) {
                    return Err(bad("link", &l.name, "<collision><origin>"));
                }
                let dims: Vec<f64> = match &c.geometry {
                    urdf_rs::Geometry::Box { size } => size.to_vec(),
                    urdf_rs::Geometry::Cylinder { radius, length }
                    | urdf_rs::Geometry::Capsule { radius, length } => vec![*radius, *length],
                    urdf_rs::Geometry::Sphere { radius } => vec![*radius],
                    urdf_rs::Geometry::Mesh { scale, .. } => {
                        scale.map(|s| s.to_vec()).unwrap_or_default()
                    }
                };
                if !finite(&dims) {
                    return Err(bad("link", &l.name, "<collision><geometry> size"));
                }
            }
        }
        for j in &self.robot.joints {
            if !finite(&[*j.origin.xyz, *j.origin.rpy].concat()) {
                return Err(bad("joint", &j.name, "<origin>"));
            }
            if !finite(&j.axis.xyz.0) {
                return Err(bad("joint", &j.name, "<axis>"));
            }
            let lim = &j.limit;
            if [lim.lower, lim.upper, lim.effort, lim.velocity]
                .iter()
                .any(|x| x.is_nan())
            {
                return Err(bad("joint", &j.name, "<limit>"));
            }
            if let Some(m) = &j.mimic
                && m.multiplier
                    .into_iter()
                    .chain(m.offset)
                    .any(|x| !x.is_finite())
            {
                return Err(bad("joint", &j.name, "<mimic> multiplier or offset"));
            }
        }
        Ok(())
    }
}

/// Where a mesh `filename` from a URDF lives on disk, as the major simulators find it
/// without ROS:
///
/// - `package://NAME/rest`: `[package_roots]`'s entry for NAME first; then, for each folder
///   from the URDF's own up to the filesystem root, `folder/NAME/rest` and then
///   `folder/rest` (PyBullet's data writes `package://meshes/...` with `meshes/` beside the
///   URDF; ROS packages keep the URDF in `NAME/urdf/`). The first file that exists wins; the
///   error lists every place tried.
/// - `file:///abs`: that path.
/// - anything else without a scheme: relative to the URDF's folder (`../` allowed).
pub fn resolve_mesh_path(
    filename: &str,
    urdf_dir: &Path,
    package_roots: &BTreeMap<String, PathBuf>,
) -> Result<PathBuf, String> {
    if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inner) = rest
            .split_once('/')
            .ok_or_else(|| format!("`{filename}` has no path after the package name"))?;
        let mut tried = Vec::new();
        let mapped = package_roots.get(package).map(|root| root.join(inner));
        // A relative folder's ancestors stop at the working folder: go on from its absolute
        // form up to the filesystem root.
        let absolute = std::path::absolute(urdf_dir).unwrap_or_else(|_| urdf_dir.to_path_buf());
        let levels = urdf_dir.ancestors().count();
        let folders = urdf_dir
            .ancestors()
            .map(Path::to_path_buf)
            .chain(absolute.ancestors().skip(levels).map(Path::to_path_buf));
        let searched = folders.flat_map(|d| [d.join(package).join(inner), d.join(inner)]);
        for candidate in mapped.into_iter().chain(searched) {
            if candidate.is_file() {
                return Ok(candidate);
            }
            tried.push(candidate.display().to_string());
        }
        return Err(format!(
            "`{filename}`: no such file (tried {}); map the package with `[package_roots] {package} = \"DIR\"` in gripper.toml",
            tried.join(", ")
        ));
    }
    if let Some(rest) = filename.strip_prefix("file://") {
        return Ok(PathBuf::from(rest));
    }
    if filename.contains("://") {
        return Err(format!(
            "`{filename}`: only package://, file:// and plain paths are supported"
        ));
    }
    Ok(urdf_dir.join(filename))
}

/// The namespace graspbed gives an undeclared prefix so that the file parses.
const UNDECLARED: &str = "urn:graspbed:undeclared:";

/// `text` without the elements whose tag carries a namespace prefix the file never declares
/// (Drake's `<drake:collision_filter_group>`, other tools' extensions), and their names.
/// Such elements sit outside the robot model; PyBullet and MuJoCo skip them, while an XML
/// parser refuses the whole file. They are blanked with spaces (newlines kept), so every
/// line number of the rest stays what the user sees in the file. An undeclared `xacro:`
/// prefix is left in: real xacro must be refused, not half-read.
fn without_undeclared_prefixes(text: &str) -> Result<(String, Vec<String>), roxmltree::Error> {
    let mut declared = String::new();
    let mut prefixes: Vec<String> = Vec::new();
    // Find the prefixes one parse error at a time (a file names a handful at most).
    let root_tag_end = loop {
        let Some(at) = root_start_tag_end(text) else {
            return roxmltree::Document::parse(text).map(|_| (text.to_string(), Vec::new()));
        };
        let mut probe = text.to_string();
        probe.insert_str(at, &declared);
        match roxmltree::Document::parse(&probe) {
            Ok(_) => break at,
            Err(roxmltree::Error::UnknownNamespace(prefix, _))
                if !prefixes.contains(&prefix) && prefixes.len() < 64 =>
            {
                declared.push_str(&format!(" xmlns:{prefix}=\"{UNDECLARED}{prefix}\""));
                prefixes.push(prefix);
            }
            Err(e) => return Err(e),
        }
    };
    if prefixes.is_empty() {
        return Ok((text.to_string(), Vec::new()));
    }
    let mut probe = text.to_string();
    probe.insert_str(root_tag_end, &declared);
    let doc = roxmltree::Document::parse(&probe)?;
    let mut names = Vec::new();
    let mut blank = Vec::new();
    for node in doc.descendants().filter(|n| n.is_element()) {
        let Some(ns) = node.tag_name().namespace() else {
            continue;
        };
        let Some(prefix) = ns.strip_prefix(UNDECLARED) else {
            continue;
        };
        if prefix == "xacro" {
            continue;
        }
        // Nested ones go with their parent.
        if node
            .ancestors()
            .skip(1)
            .any(|a| a.tag_name().namespace() == Some(ns) && a.is_element())
        {
            continue;
        }
        let name = format!("<{prefix}:{}>", node.tag_name().name());
        if !names.contains(&name) {
            names.push(name);
        }
        blank.push(node.range());
    }
    let mut bytes = probe.into_bytes();
    for r in blank {
        for b in &mut bytes[r] {
            if *b != b'\n' {
                *b = b' ';
            }
        }
    }
    let mut out = String::from_utf8(bytes).unwrap_or_default();
    out.replace_range(root_tag_end..root_tag_end + declared.len(), "");
    Ok((out, names))
}

/// Where attributes may be appended to the root element's start tag: the offset of its `>`
/// (or `/>`), found by a light scan that skips the prolog, comments and processing
/// instructions.
fn root_start_tag_end(text: &str) -> Option<usize> {
    let mut i = 0;
    while let Some(off) = text[i..].find('<') {
        let at = i + off;
        let rest = &text[at..];
        if rest.starts_with("<?") {
            i = at + rest.find("?>")? + 2;
        } else if rest.starts_with("<!--") {
            i = at + rest.find("-->")? + 3;
        } else if rest.starts_with("<!") {
            i = at + rest.find('>')? + 1;
        } else {
            // The root's start tag: its end is the first `>` outside quotes.
            let mut quote = None;
            for (k, c) in rest.char_indices() {
                match (quote, c) {
                    (None, '"' | '\'') => quote = Some(c),
                    (Some(q), c) if c == q => quote = None,
                    (None, '>') => {
                        let end = at + k;
                        return Some(if text[..end].ends_with('/') {
                            end - 1
                        } else {
                            end
                        });
                    }
                    _ => {}
                }
            }
            return None;
        }
    }
    None
}

/// The byte offset of the `</tag>` that closes an element (or of `/>` for an empty one).
fn closing_tag_start(text: &str, range: std::ops::Range<usize>) -> usize {
    let element = &text[range.clone()];
    if element.ends_with("/>") {
        // An empty <inertial/>: there is nothing to insert into; urdf-rs will report it.
        return range.end;
    }
    range.start + element.rfind("</").unwrap_or(element.len())
}

fn xacro_error(path: &Path) -> AssetError {
    AssetError::unsupported(
        path,
        "xacro is not supported: expand it to plain URDF first (e.g. `xacro robot.urdf.xacro > robot.urdf`, \
         with ROS or PyPI's standalone `xacro`) and point gripper.toml at the result",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undeclared_extension_prefixes_are_blanked_and_named() {
        let text = "<?xml version=\"1.0\"?>\n<!-- a hand -->\n<robot name=\"h\">\n  <link name=\"a\"/>\n  <drake:collision_filter_group name=\"g\">\n    <drake:member link=\"a\"/>\n  </drake:collision_filter_group>\n  <gazebo:plugin/>\n  <link name=\"b\"/>\n</robot>\n";
        let (out, names) = without_undeclared_prefixes(text).unwrap();
        assert_eq!(names, ["<drake:collision_filter_group>", "<gazebo:plugin>"]);
        assert_eq!(out.lines().count(), text.lines().count());
        assert_eq!(out.len(), text.len());
        assert!(!out.contains("drake") && !out.contains("gazebo"));
        assert!(out.lines().nth(8).unwrap().contains("<link name=\"b\"/>"));
        let doc = roxmltree::Document::parse(&out).unwrap();
        assert_eq!(
            doc.root_element()
                .children()
                .filter(|n| n.is_element())
                .count(),
            2
        );
        // A file without them is untouched.
        let plain = "<robot name=\"h\"><link name=\"a\"/></robot>";
        assert_eq!(
            without_undeclared_prefixes(plain).unwrap(),
            (plain.into(), vec![])
        );
        // Undeclared xacro stays, so that xacro is still refused.
        let xacro = "<robot name=\"h\"><xacro:macro name=\"m\"/></robot>";
        let (out, names) = without_undeclared_prefixes(xacro).unwrap();
        assert!(names.is_empty() && out.contains("xacro:macro"));
        // Broken XML is still an error.
        assert!(without_undeclared_prefixes("<robot><link></robot>").is_err());
    }

    #[test]
    fn package_paths_resolve_as_simulators_find_them() {
        let root = std::env::temp_dir().join(format!("graspbed-pkg-{}", std::process::id()));
        let touch = |rel: &str| {
            let p = root.join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(&p, "v 0 0 0\n").unwrap();
            p
        };
        // PyBullet: `package://meshes/...` with meshes/ beside the URDF.
        let pybullet = touch("pybullet/franka/meshes/collision/hand.obj");
        let dir = root.join("pybullet/franka");
        let none = BTreeMap::new();
        assert_eq!(
            resolve_mesh_path("package://meshes/collision/hand.obj", &dir, &none).unwrap(),
            pybullet
        );
        // ROS layout: NAME/urdf/hand.urdf and NAME/meshes/a.stl, found from an ancestor.
        let ros = touch("ws/hand_pkg/meshes/a.stl");
        let urdf_dir = root.join("ws/hand_pkg/urdf");
        std::fs::create_dir_all(&urdf_dir).unwrap();
        assert_eq!(
            resolve_mesh_path("package://hand_pkg/meshes/a.stl", &urdf_dir, &none).unwrap(),
            ros
        );
        // A mapped package wins.
        let mapped = touch("elsewhere/meshes/a.stl");
        let mut roots = BTreeMap::new();
        roots.insert("hand_pkg".to_string(), root.join("elsewhere"));
        assert_eq!(
            resolve_mesh_path("package://hand_pkg/meshes/a.stl", &urdf_dir, &roots).unwrap(),
            mapped
        );
        // Missing: every place tried is named.
        let e = resolve_mesh_path("package://nope/m.stl", &dir, &none).unwrap_err();
        assert!(
            e.contains(&dir.join("nope/m.stl").display().to_string())
                && e.contains(&dir.join("m.stl").display().to_string())
                && e.contains("[package_roots]"),
            "{e}"
        );
        let d = Path::new("/robots/hand");
        assert_eq!(
            resolve_mesh_path("file:///m/b.obj", d, &none).unwrap(),
            PathBuf::from("/m/b.obj")
        );
        assert_eq!(
            resolve_mesh_path("../x/c.dae", d, &none).unwrap(),
            PathBuf::from("/robots/hand/../x/c.dae")
        );
        assert!(resolve_mesh_path("http://x/y.stl", d, &none).is_err());
        std::fs::remove_dir_all(&root).unwrap();
    }
}
