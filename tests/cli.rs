//! The `phongrt` command as a user runs it.

mod common;

use std::process::Command;

fn phongrt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_phongrt"))
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("phongrt-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn no_arguments_renders_the_default_scene_with_a_summary() {
    let dir = temp_dir("default");
    let out = phongrt().current_dir(&dir).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    for part in [
        "320x240",
        "16 spp",
        "300 tiles",
        " s ",
        "tiles/s",
        "Mrays/s",
    ] {
        assert!(stdout.contains(part), "summary lacks `{part}`: {stdout}");
    }
    let png = image::open(dir.join("renders/default.png")).unwrap();
    assert_eq!((png.width(), png.height()), (320, 240));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Ctrl-C (SIGINT) stops a render at the next tile: exit status 130, a message, and the image
/// already at the output path left as it was, with nothing written beside it.
#[cfg(unix)]
#[test]
fn an_interrupted_render_exits_with_130_and_keeps_the_old_image() {
    let dir = temp_dir("interrupt");
    let image = dir.join("image.exr");
    std::fs::write(&image, b"the old image").unwrap();
    let scene = common::root().join("scenes/spheres.ron");
    // Minutes of work, so that the signal comes while it renders.
    let child = phongrt()
        .args(["render", scene.to_str().unwrap()])
        .args(["--size", "3840x2160", "--samples", "1024", "-o"])
        .arg(&image)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    let kill = Command::new("sh")
        .args(["-c", &format!("kill -INT {}", child.id())])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("interrupted; no image was written"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&image).unwrap(), b"the old image");
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        1,
        "a file was left"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn render_writes_png_and_exr_from_one_render_with_overrides() {
    let dir = temp_dir("both");
    let scene = common::root().join("scenes/spheres.ron");
    let out = phongrt()
        .args([
            "render",
            scene.to_str().unwrap(),
            "--samples",
            "2",
            "--size",
            "64x48",
            "--tile",
            "8",
            "--threads",
            "1",
        ])
        .arg("-o")
        .arg(dir.join("a.png"))
        .arg("-o")
        .arg(dir.join("a.exr"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("64x48, 2 spp, 48 tiles"));
    let exr = phongrt::image::read_exr(&dir.join("a.exr")).unwrap();
    let png = image::open(dir.join("a.png")).unwrap().to_rgb8();
    assert_eq!((exr.width, exr.height), (64, 48));
    // The PNG is the EXR through the sRGB curve.
    let srgb = exr.to_srgb8();
    assert_eq!(png.as_raw(), &srgb);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sphere_front_end_writes_an_image() {
    let dir = temp_dir("sphere");
    let out = phongrt()
        .args(["sphere", "--size", "32", "-o"])
        .arg(dir.join("s.png"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(image::open(dir.join("s.png")).unwrap().width(), 32);
    std::fs::remove_dir_all(&dir).unwrap();
}
