//! Property-based tests: random and mutated scene text and mesh files fed to the loaders must
//! give a value or a located error, never a panic, and never an allocation the input does not
//! justify (10 000 cases each, as CI runs them); a binary PLY cut short anywhere in its payload
//! names the element and record where it breaks.

use std::path::{Path, PathBuf};

use phongrt::scene::Scene;
use phongrt::scene::mesh_file::{parse_obj, parse_ply};
use proptest::prelude::*;

const SCENE: &str = include_str!("bad/unknown_field.ron");

fn base() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/bad")
}

/// Pieces that are likely to reach interesting parser and validator states.
const SNIPPETS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "\"",
    "-",
    ".",
    "e",
    "0",
    "1",
    "NaN",
    "inf",
    "-inf",
    "1e39",
    "-1e39",
    "1e308",
    "99999999999999999999",
    "0.0",
    "-0.0",
    "Some(",
    "None",
    "Sphere(",
    "Mesh(",
    "Point(",
    "Spot(",
    "Directional(",
    "InverseSquare",
    "Attenuation(",
    "Smooth",
    "Gouraud",
    "radius: ",
    "material: \"red\"",
    "path: \"meshes/quad.obj\"",
    "//",
    "/*",
    "\n",
    "transform: [Scale((0.0, 1.0, 1.0))]",
    "cutoff: 90.0",
    "beam: 95.0",
    "width: 16385",
    "\u{feff}",
    "\"red\": (kd: (1.0, 0.0, 0.0)),",
];

#[derive(Clone, Debug)]
enum Edit {
    Delete(usize, usize),
    Insert(usize, usize),
    Replace(usize, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1usize..12).prop_map(|(at, n)| Edit::Delete(at, n)),
        (any::<usize>(), 0..SNIPPETS.len()).prop_map(|(at, k)| Edit::Insert(at, k)),
        (any::<usize>(), 0..SNIPPETS.len()).prop_map(|(at, k)| Edit::Replace(at, k)),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for e in edits {
        let len = chars.len().max(1);
        match *e {
            Edit::Delete(at, n) => {
                let at = at % len;
                let end = (at + n).min(chars.len());
                chars.drain(at.min(chars.len())..end);
            }
            Edit::Insert(at, k) => {
                let at = at % (chars.len() + 1);
                chars.splice(at..at, SNIPPETS[k].chars());
            }
            Edit::Replace(at, k) => {
                let at = at % len;
                let end = (at + SNIPPETS[k].len()).min(chars.len());
                chars.splice(at.min(chars.len())..end, SNIPPETS[k].chars());
            }
        }
    }
    chars.into_iter().collect()
}

const OBJ: &str =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\nf 1/1/1 2/1/1 3/1/1 4/1/1\nf -1 -2 -3\n";
const PLY: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0 0 0 1\n1 0 0 0 0 1\n1 1 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n4 0 1 2 3\n";

fn binary_ply() -> Vec<u8> {
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in v {
            bytes.extend(c.to_le_bytes());
        }
    }
    bytes.push(3);
    for i in [0u32, 1, 2] {
        bytes.extend(i.to_le_bytes());
    }
    bytes
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scene_text_never_panics(edits in prop::collection::vec(edit(), 1..6)) {
        let text = apply(SCENE, &edits);
        if let Err(e) = Scene::from_ron(&text, Path::new("fuzz.ron"), &base()) {
            prop_assert!(!e.message.is_empty());
            if let Some(l) = e.location {
                // Positions in the scene text must lie inside it.
                if e.file == Path::new("fuzz.ron") {
                    prop_assert!(l.line >= 1 && l.line <= text.lines().count() + 1, "{e}");
                }
            }
        }
    }

    #[test]
    fn mutated_and_random_mesh_files_never_panic(
        edits in prop::collection::vec(edit(), 0..6),
        noise in prop::collection::vec(any::<u8>(), 0..64),
        flips in prop::collection::vec((any::<usize>(), any::<u8>()), 0..4),
    ) {
        let obj = apply(OBJ, &edits);
        let _ = parse_obj(Path::new("fuzz.obj"), obj.as_bytes());
        let ply = apply(PLY, &edits);
        let _ = parse_ply(Path::new("fuzz.ply"), ply.as_bytes());
        let mut binary = binary_ply();
        for &(at, byte) in &flips {
            let at = at % binary.len();
            binary[at] = byte;
        }
        binary.extend(&noise);
        let _ = parse_ply(Path::new("fuzz.ply"), &binary);
        let _ = parse_obj(Path::new("fuzz.obj"), &noise);
        let _ = parse_ply(Path::new("fuzz.ply"), &noise);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2_000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn binary_ply_cut_anywhere_in_its_payload_names_the_record(cut in 0usize..10_000) {
        let bytes = binary_ply();
        let payload = bytes.len() - 3 * 12 - 13;
        let cut = payload + cut % (bytes.len() - payload);
        let e = parse_ply(Path::new("cut.ply"), &bytes[..cut]).unwrap_err();
        let named = e.message.contains("vertex ") && e.message.contains(" of 3")
            || e.message.contains("face 0 of 1");
        prop_assert!(named, "cut at {}: {}", cut, e);
    }
}

#[test]
fn a_ply_header_claiming_a_trillion_faces_is_refused_without_allocating() {
    let text = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1000000000000\nproperty list uchar uint vertex_indices\nend_header\n";
    let e = parse_ply(Path::new("huge.ply"), text.as_bytes()).unwrap_err();
    assert!(e.message.contains("MiB"), "{e}");
}
