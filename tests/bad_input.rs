//! Bad input as a user meets it: every file in tests/bad/ is a scene with one mistake, whose
//! first two lines say what the message must contain (`// expect: ...`) and where it must point
//! (`// at: FILE:LINE:COLUMN`). The binary must exit with status 2, print that message at that
//! location, never panic, and create no output file.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::root;

fn phongrt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_phongrt"))
}

fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("phongrt-bad-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn every_bad_scene_gets_a_located_message_and_exit_status_2() {
    let cases = common::files_with_extension("tests/bad", "ron");
    assert!(cases.len() >= 30, "only {} bad scenes", cases.len());
    let out_dir = fresh_dir("scenes");
    let mut failures = Vec::new();
    for case in &cases {
        let text = std::fs::read_to_string(case).unwrap();
        let mut lines = text.lines();
        let expect = lines
            .next()
            .and_then(|l| l.strip_prefix("// expect: "))
            .expect("expect line");
        let at = lines
            .next()
            .and_then(|l| l.strip_prefix("// at: "))
            .expect("at line");
        let out = phongrt()
            .current_dir(root())
            .arg("render")
            .arg(case)
            .arg("-o")
            .arg(out_dir.join("out.png"))
            .arg("-o")
            .arg(out_dir.join("out.exr"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let name = case.file_name().unwrap().to_string_lossy();
        let message = stderr.lines().next().unwrap_or("");
        if out.status.code() != Some(2) {
            failures.push(format!("{name}: exit {:?}: {stderr}", out.status.code()));
        } else if !message.starts_with("error: ") || !message.contains(expect) {
            failures.push(format!("{name}: message lacks `{expect}`: {stderr}"));
        } else if !message.contains(&format!("{at}:")) && !message.contains(&format!("{at})")) {
            failures.push(format!("{name}: message lacks location `{at}`: {stderr}"));
        } else if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
            failures.push(format!("{name}: panic reached the user: {stderr}"));
        }
        let left = files_in(&out_dir);
        if !left.is_empty() {
            failures.push(format!("{name}: left files behind: {left:?}"));
        }
    }
    std::fs::remove_dir_all(&out_dir).unwrap();
    assert!(
        failures.is_empty(),
        "{} of {} failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn bad_output_paths_are_refused_before_rendering() {
    let dir = fresh_dir("outputs");
    let scene = root().join("scenes/spheres.ron");
    for (output, fragment) in [
        (dir.join("out.jpg"), "unknown image extension `.jpg`"),
        (dir.join("no/such/dir/out.png"), "does not exist"),
        (dir.join("noextension"), "no extension"),
    ] {
        let out = phongrt()
            .arg("render")
            .arg(&scene)
            .arg("-o")
            .arg(&output)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(fragment), "{stderr}");
        assert!(stderr.contains(&output.display().to_string()), "{stderr}");
    }
    assert!(files_in(&dir).is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_flags_exit_with_status_2() {
    let scene = root().join("scenes/spheres.ron");
    for flags in [
        vec!["--samples", "0"],
        vec!["--tile", "0"],
        vec!["--threads", "0"],
        vec!["--size", "0x10"],
        vec!["--size", "banana"],
        vec!["--samples", "-3"],
    ] {
        let out = phongrt()
            .arg("render")
            .arg(&scene)
            .args(["-o", "/tmp/never-written.png"])
            .args(&flags)
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(2),
            "{flags:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert!(!Path::new("/tmp/never-written.png").exists());
}

#[test]
fn a_failed_render_leaves_an_existing_image_untouched() {
    let dir = fresh_dir("keep");
    let image = dir.join("keep.png");
    std::fs::write(&image, b"previous image bytes").unwrap();
    let out = phongrt()
        .current_dir(root())
        .args(["render", "tests/bad/missing_mesh_file.ron", "-o"])
        .arg(&image)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(std::fs::read(&image).unwrap(), b"previous image bytes");
    assert_eq!(files_in(&dir), vec!["keep.png".to_string()]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ctrl_c_stops_a_render_promptly_and_keeps_the_old_image() {
    let dir = fresh_dir("interrupt");
    let image = dir.join("big.png");
    std::fs::write(&image, b"previous image bytes").unwrap();
    let mut child = phongrt()
        .arg("render")
        .arg(root().join("scenes/big_mesh.ron"))
        .args(["--size", "4000x3000", "--samples", "64", "-o"])
        .arg(&image)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let started = std::time::Instant::now();
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    let waited = started.elapsed();
    assert_eq!(status.code(), Some(130));
    assert!(waited.as_secs_f64() < 10.0, "took {waited:?} to stop");
    assert_eq!(std::fs::read(&image).unwrap(), b"previous image bytes");
    assert_eq!(files_in(&dir), vec!["big.png".to_string()]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs `phongrt render SCENE -o IMAGE` in the repository root; kills it and fails when it
/// has not finished within 20 s (a hang, not a slow run).
fn render_bounded(scene: &Path, image: &Path) -> std::process::Output {
    let args = [Path::new("render"), scene, Path::new("-o"), image];
    let mut child = phongrt()
        .current_dir(root())
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed().as_secs() > 20 {
            child.kill().unwrap();
            panic!("phongrt render {} hung", scene.display());
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// A scene in `dir` whose second object is the mesh at `mesh` (relative to `dir`).
fn scene_with_mesh(dir: &Path, mesh: &str) -> PathBuf {
    let scene = dir.join("scene.ron");
    let text = std::fs::read_to_string(root().join("tests/bad/mesh_is_device.ron"))
        .unwrap()
        .replace("/dev/zero", mesh);
    std::fs::write(&scene, text).unwrap();
    scene
}

#[test]
fn every_accepted_scene_renders_with_exactly_its_warnings() {
    // tests/accepted/ holds scenes that must render: the `// warn: ` lines say which warnings
    // phongrt prints (`none` for none).
    let cases = common::files_with_extension("tests/accepted", "ron");
    assert!(cases.len() >= 4, "{cases:?}");
    let dir = fresh_dir("accepted");
    for case in &cases {
        let text = std::fs::read_to_string(case).unwrap();
        let expected: Vec<&str> = text
            .lines()
            .filter_map(|l| l.trim_start_matches('\u{feff}').strip_prefix("// warn: "))
            .filter(|w| *w != "none")
            .collect();
        let image = dir.join("out.png");
        // Relative to the repository, so that warnings name files as the `// warn:` lines do.
        let out = render_bounded(case.strip_prefix(root()).unwrap(), &image);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{}: {stderr}", case.display());
        let warnings: Vec<&str> = stderr
            .lines()
            .filter_map(|l| l.strip_prefix("warning: "))
            .collect();
        assert_eq!(warnings, expected, "{}", case.display());
        assert!(image.is_file(), "{}", case.display());
        std::fs::remove_file(&image).unwrap();
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_byte_order_mark_changes_nothing_in_the_image() {
    let dir = fresh_dir("bom");
    let with = root().join("tests/accepted/bom.ron");
    let without = dir.join("bom.ron");
    let text = std::fs::read_to_string(&with).unwrap();
    assert!(text.starts_with('\u{feff}'));
    std::fs::write(&without, text.trim_start_matches('\u{feff}')).unwrap();
    let render = |scene: &Path, name: &str| {
        let image = dir.join(name);
        let out = render_bounded(scene, &image);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read(image).unwrap()
    };
    assert_eq!(render(&with, "with.png"), render(&without, "without.png"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(unix)]
#[test]
fn paths_that_are_not_regular_files_are_refused_before_reading() {
    // A device and a FIFO, as the scene and as a mesh: each would block or read forever.
    let dir = fresh_dir("special");
    let fifo = dir.join("fifo.ply");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let scene = scene_with_mesh(&dir, &fifo.display().to_string());
    // And as a texture: a FIFO and a device.
    let textured = |name: &str, texture: &str| {
        let path = dir.join(name);
        let text = format!(
            r#"Scene(camera: (position: (0.0, 0.0, 5.0), look_at: (0.0, 0.0, 0.0), fov: 40.0),
                film: (width: 8, height: 8),
                materials: {{ "t": (kd: Texture(path: "{texture}")) }},
                objects: [ Sphere(center: (0.0, 0.0, 0.0), radius: 1.0, material: "t") ])"#
        );
        std::fs::write(&path, text).unwrap();
        path
    };
    let texture_fifo = textured("texture_fifo.ron", &fifo.display().to_string());
    let texture_device = textured("texture_device.ron", "/dev/zero");
    let image = dir.join("out.png");
    for target in [
        Path::new("/dev/zero"),
        fifo.as_path(),
        scene.as_path(),
        texture_fifo.as_path(),
        texture_device.as_path(),
    ] {
        let out = render_bounded(target, &image);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {stderr}", target.display());
        assert!(stderr.contains("is not a regular file"), "{stderr}");
        assert!(!image.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_huge_sparse_mesh_is_refused_without_reading_it() {
    // 3 GiB of holes: within the size limit, so only the NUL bytes of its first block tell.
    let dir = fresh_dir("sparse");
    let mesh = dir.join("sparse.obj");
    std::fs::File::create(&mesh)
        .unwrap()
        .set_len(3 << 30)
        .unwrap();
    let scene = scene_with_mesh(&dir, "sparse.obj");
    let image = dir.join("out.png");
    let out = render_bounded(&scene, &image);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("sparse.obj:1:1: mesh file holds a NUL byte"),
        "{stderr}"
    );
    assert!(!image.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
