//! `phongrt render --shard I/N` and `phongrt merge` as a cluster job runs them: the merged image
//! is the unsharded render bit for bit, and parts that do not make one film are refused with
//! exit status 2 and nothing written.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn phongrt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_phongrt"))
        .args(args)
        .output()
        .unwrap()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("phongrt-shard-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn text(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn succeeds(out: Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Exit status 2 with a message; returns stderr.
fn refused(out: Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!stderr.trim().is_empty());
    stderr
}

/// Renders shard `i/n` of `scene` with extra `options` into `dir/part{i}.exr`.
fn shard(scene: &Path, dir: &Path, i: u32, n: u32, options: &[&str]) -> PathBuf {
    let part = dir.join(format!("part{i}.exr"));
    let spec = format!("{i}/{n}");
    let mut args = vec!["render", text(scene), "--shard", &spec, "-o", text(&part)];
    args.extend_from_slice(options);
    let stdout = succeeds(phongrt(&args));
    assert!(stdout.contains(&format!("shard {i}/{n}")), "{stdout}");
    part
}

fn merge(parts: &[&Path], output: &Path) -> Output {
    let mut args = vec!["merge"];
    args.extend(parts.iter().map(|p| text(p)));
    args.extend(["-o", text(output)]);
    phongrt(&args)
}

fn exr_bits(path: &Path) -> (u32, u32, Vec<u32>) {
    let image = phongrt::image::read_exr(path).unwrap();
    let bits = image
        .pixels
        .iter()
        .flat_map(|p| p.to_array())
        .map(f32::to_bits)
        .collect();
    (image.width, image.height, bits)
}

/// A mesh scene at a size whose 10 block rows do not split evenly and whose last row is short.
const SIZE: &str = "96x76";

fn meshes() -> PathBuf {
    common::root().join("scenes/meshes.ron")
}

fn sharded_equals_whole(name: &str, sampling: &[&str], n: u32) {
    let dir = temp_dir(name);
    let mut options = vec!["--size", SIZE];
    options.extend_from_slice(sampling);
    let (whole_exr, whole_png) = (dir.join("whole.exr"), dir.join("whole.png"));
    let scene = meshes();
    let mut args = vec!["render", text(&scene)];
    args.extend_from_slice(&options);
    args.extend(["-o", text(&whole_exr), "-o", text(&whole_png)]);
    succeeds(phongrt(&args));
    // Shards run with other tile sizes and thread counts than the whole render.
    options.extend(["--tile", "8", "--threads", "1"]);
    let parts: Vec<PathBuf> = (0..n)
        .map(|i| shard(&meshes(), &dir, i, n, &options))
        .collect();
    // Any order: reversed, with the first and last swapped.
    let mut order: Vec<&Path> = parts.iter().rev().map(PathBuf::as_path).collect();
    let last = order.len() - 1;
    order.swap(0, last);
    let (merged_exr, merged_png) = (dir.join("merged.exr"), dir.join("merged.png"));
    let stdout = succeeds(merge(&order, &merged_exr));
    assert!(
        stdout.contains(&format!("merged {n} of {n} shards")),
        "{stdout}"
    );
    succeeds(merge(&order, &merged_png));
    assert_eq!(exr_bits(&merged_exr), exr_bits(&whole_exr));
    assert_eq!(
        std::fs::read(&merged_exr).unwrap(),
        std::fs::read(&whole_exr).unwrap()
    );
    assert_eq!(
        std::fs::read(&merged_png).unwrap(),
        std::fs::read(&whole_png).unwrap()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn uniform_shards_merge_into_the_whole_render_bit_for_bit() {
    sharded_equals_whole("uniform", &["--samples", "3"], 4);
}

#[test]
fn adaptive_shards_merge_into_the_whole_render_bit_for_bit() {
    // Adaptive sampling refines from neighbors and border probes across shard edges.
    sharded_equals_whole(
        "adaptive",
        &["--max-samples", "16", "--threshold", "0.02"],
        3,
    );
}

#[test]
fn a_part_is_an_exr_of_its_rows_inside_the_whole_display_window() {
    let dir = temp_dir("part");
    let part = shard(&meshes(), &dir, 2, 3, &["--size", SIZE, "--samples", "1"]);
    let (image, exr) = phongrt::image::read_exr_part(&part).unwrap();
    // 10 block rows in 3 shards: block rows 6..10, film rows 48..76.
    assert_eq!((image.width, image.height), (96, 28));
    assert_eq!(exr.first_row, 48);
    assert_eq!(exr.display, (96, 76));
    // One attribute, a line per field.
    assert_eq!(exr.attributes.len(), 1, "{:?}", exr.attributes);
    let (name, identity) = &exr.attributes[0];
    assert_eq!(name, "phongrt.part");
    let value = |field: &str| {
        identity
            .lines()
            .find_map(|line| line.strip_prefix(&format!("{field}: ")))
            .unwrap_or_else(|| panic!("{field} missing: {identity:?}"))
            .to_string()
    };
    assert_eq!(value("shard"), "2/3");
    assert_eq!(value("film"), "96x76");
    assert_eq!(value("version"), env!("CARGO_PKG_VERSION"));
    assert!(value("settings").contains("1 samples"));
    assert_eq!(value("inputs").len(), 32);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_same_shard_rendered_twice_is_the_same_file() {
    // Each process seeds its hash maps afresh, so attributes kept in one came out in a
    // different order, and different bytes, from run to run.
    let dir = temp_dir("twice");
    let options = ["--size", SIZE, "--samples", "1"];
    let first = std::fs::read(shard(&meshes(), &dir, 1, 3, &options)).unwrap();
    for _ in 0..4 {
        let again = std::fs::read(shard(&meshes(), &dir, 1, 3, &options)).unwrap();
        assert!(first == again, "the part's bytes changed between runs");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn merge_names_the_missing_shards_and_writes_nothing() {
    let dir = temp_dir("missing");
    let options = ["--size", SIZE, "--samples", "1"];
    let parts: Vec<PathBuf> = [0, 2, 4]
        .into_iter()
        .map(|i| shard(&meshes(), &dir, i, 5, &options))
        .collect();
    let out = dir.join("merged.png");
    std::fs::write(&out, b"an earlier image").unwrap();
    let refs: Vec<&Path> = parts.iter().map(PathBuf::as_path).collect();
    let stderr = refused(merge(&refs, &out));
    assert!(stderr.contains("missing 2 of the 5 shards"), "{stderr}");
    assert!(
        stderr.contains("--shard 1/5") && stderr.contains("--shard 3/5"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"an earlier image");
    // Re-running only the named shards completes the film.
    let more: Vec<PathBuf> = [1, 3]
        .into_iter()
        .map(|i| shard(&meshes(), &dir, i, 5, &options))
        .collect();
    let all: Vec<&Path> = parts.iter().chain(&more).map(PathBuf::as_path).collect();
    succeeds(merge(&all, &out));
    assert!(image::open(&out).is_ok());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A merge of `parts` that must be refused with a message containing `expect`, leaving no file.
fn merge_refuses(dir: &Path, parts: &[&Path], expect: &str) {
    let out = dir.join("refused.exr");
    let stderr = refused(merge(parts, &out));
    assert!(
        stderr.to_lowercase().contains(&expect.to_lowercase()),
        "expected `{expect}` in: {stderr}"
    );
    assert!(!out.exists(), "{stderr}");
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("refused"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn merge_refuses_parts_that_do_not_make_one_film() {
    let dir = temp_dir("refuse");
    let options = ["--size", SIZE, "--samples", "1"];
    let p0 = shard(&meshes(), &dir, 0, 2, &options);
    let p1 = shard(&meshes(), &dir, 1, 2, &options);
    let other = temp_dir("refuse-other");
    let scene_shard = shard(
        &common::root().join("scenes/spheres.ron"),
        &other,
        1,
        2,
        &options,
    );
    std::fs::rename(&scene_shard, other.join("scene.exr")).unwrap();
    let scene_shard = other.join("scene.exr");
    let film_shard = shard(
        &meshes(),
        &other,
        1,
        2,
        &["--size", "96x80", "--samples", "1"],
    );
    std::fs::rename(&film_shard, other.join("film.exr")).unwrap();
    let samples_shard = shard(&meshes(), &other, 1, 2, &["--size", SIZE, "--samples", "2"]);
    std::fs::rename(&samples_shard, other.join("samples.exr")).unwrap();
    let count_shard = shard(&meshes(), &other, 1, 3, &options);
    std::fs::rename(&count_shard, other.join("count.exr")).unwrap();
    let (film, samples, count) = (
        other.join("film.exr"),
        other.join("samples.exr"),
        other.join("count.exr"),
    );
    merge_refuses(&dir, &[&p0, &p0, &p1], "given twice");
    merge_refuses(&dir, &[&p0, &scene_shard], "scenes or meshes");
    merge_refuses(&dir, &[&p0, &film], "films differ");
    merge_refuses(&dir, &[&p0, &samples], "settings differ");
    merge_refuses(&dir, &[&p0, &count], "shard counts differ");

    // A whole render is an EXR, but not a part.
    let whole = dir.join("whole.exr");
    succeeds(phongrt(&[
        "render",
        text(&meshes()),
        "--size",
        SIZE,
        "--samples",
        "1",
        "-o",
        text(&whole),
    ]));
    merge_refuses(&dir, &[&p0, &whole], "phongrt.part attribute");
    // A truncated part and a file that is not an EXR at all.
    let bytes = std::fs::read(&p1).unwrap();
    let truncated = dir.join("truncated.exr");
    std::fs::write(&truncated, &bytes[..bytes.len() * 2 / 3]).unwrap();
    merge_refuses(&dir, &[&p0, &truncated], "truncated.exr");
    let foreign = dir.join("notes.exr");
    std::fs::write(&foreign, "not an image\n").unwrap();
    merge_refuses(&dir, &[&p0, &foreign], "notes.exr");
    merge_refuses(&dir, &[&p0, &dir.join("absent.exr")], "absent.exr");
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&other).unwrap();
}

#[test]
fn a_changed_mesh_file_makes_parts_of_another_render() {
    let dir = temp_dir("mesh-changed");
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    let source = common::root().join("scenes");
    std::fs::copy(source.join("meshes.ron"), dir.join("meshes.ron")).unwrap();
    for mesh in ["floor.obj", "ico320.ply"] {
        std::fs::copy(
            source.join("meshes").join(mesh),
            dir.join("meshes").join(mesh),
        )
        .unwrap();
    }
    let scene = dir.join("meshes.ron");
    let options = ["--size", SIZE, "--samples", "1"];
    let p0 = shard(&scene, &dir, 0, 2, &options);
    std::fs::rename(&p0, dir.join("before.exr")).unwrap();
    let mut obj = std::fs::read_to_string(dir.join("meshes/floor.obj")).unwrap();
    obj.push_str("# edited\n");
    std::fs::write(dir.join("meshes/floor.obj"), obj).unwrap();
    let p1 = shard(&scene, &dir, 1, 2, &options);
    merge_refuses(&dir, &[&dir.join("before.exr"), &p1], "scenes or meshes");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_shard_values_exit_2_and_write_nothing() {
    let dir = temp_dir("bad-values");
    let part = dir.join("part.exr");
    for (value, expect) in [
        ("0/0", "at least 1"),
        ("4/4", "numbered 0 to 3"),
        ("9/4", "numbered 0 to 3"),
        ("a/b", "I/N"),
        ("3", "I/N"),
        ("-1/4", "I/N"),
        ("1.5/4", "I/N"),
        ("1/4/2", "I/N"),
        ("11/11", "numbered 0 to 10"),
        ("0/11", "at most 10 shards"),
    ] {
        let out = phongrt(&[
            "render",
            text(&meshes()),
            "--size",
            SIZE,
            &format!("--shard={value}"),
            "-o",
            text(&part),
        ]);
        let stderr = refused(out);
        assert!(stderr.contains(expect), "--shard {value}: {stderr}");
        assert!(!part.exists(), "--shard {value}");
    }
    // A part is one EXR.
    let scene = meshes();
    for outputs in [vec!["part.png"], vec!["a.exr", "b.exr"]] {
        let mut args = vec!["render", text(&scene), "--shard", "0/2"];
        let paths: Vec<String> = outputs
            .iter()
            .map(|o| dir.join(o).display().to_string())
            .collect();
        for p in &paths {
            args.extend(["-o", p]);
        }
        let stderr = refused(phongrt(&args));
        assert!(stderr.contains("phongrt merge"), "{stderr}");
    }
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}
