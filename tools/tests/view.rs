//! `shadel view` end to end under a virtual X server (`xvfb-run`, installed by
//! scripts/setup.sh): the real window, swapchain and egui panel, driven by the same actions the
//! panel emits, with validation on; and the clear failure without a display.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

/// A fresh folder, removed with everything in it when the returned guard drops.
fn tmpdir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("shadel-view-{name}-")).tempdir().unwrap()
}

/// `shadel ARGS` in a fresh virtual X server.
fn under_xvfb(args: &[&str]) -> std::process::Output {
    let xvfb = Command::new("xvfb-run").arg("--help").output();
    assert!(xvfb.is_ok(), "xvfb-run is missing: run scripts/setup.sh (Debian package xvfb)");
    Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1920x1200x24", env!("CARGO_BIN_EXE_shadel"), "--validation"])
        .args(args)
        .output()
        .unwrap()
}

/// At 1280 × 720 and 1920 × 1080 every text the panel draws lies inside the window and inside
/// the panel, none cut off at its side (a label wider than its column once pushed the panel's
/// content past the window: "od", "ces", "e every N frames" on the left, "(off: f" on the right).
#[test]
fn panel_text_fits_the_window_at_720p_and_1080p() {
    let dir_guard = tmpdir("fit");
    let dir = dir_guard.path();
    let scene = repo("scenes/moving.toml");
    for window in ["1280x720", "1920x1080"] {
        let shot = dir.join(format!("{window}.png"));
        let o = under_xvfb(&[
            "view",
            scene.to_str().unwrap(),
            "--size",
            "64",
            "--frames",
            "2",
            "--window",
            window,
            "--screenshot",
            shot.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{window}: {}", String::from_utf8_lossy(&o.stderr));
        let r = report(&shot);
        let [w, _] = [r["size"][0].as_i64().unwrap(), r["size"][1].as_i64().unwrap()];
        assert_eq!(format!("{w}x{}", r["size"][1]), window, "{r}");
        let clipped: Vec<&str> =
            r["clipped_texts"].as_array().unwrap().iter().map(|t| t.as_str().unwrap()).collect();
        assert!(clipped.is_empty(), "{window}: texts cut off at their side: {clipped:?}");
        let panel = region(&r, "panel_region");
        let rects: Vec<[i64; 4]> = r["text_rects"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| [0, 1, 2, 3].map(|k| a[k].as_i64().unwrap()))
            .collect();
        assert!(rects.len() > 30, "{window}: the panel drew {} texts", rects.len());
        for t in &rects {
            assert!(t[0] >= 0 && t[2] <= w, "{window}: text {t:?} leaves the window");
            if t[2] > panel[0] as i64 {
                assert!(
                    t[0] >= panel[0] as i64 && t[2] <= panel[2] as i64,
                    "{window}: panel text {t:?} leaves the panel {panel:?}"
                );
            }
        }
    }
}

/// Mean and standard deviation of the luma inside `[x0, y0, x1, y1]`.
fn luma_stats(img: &image::RgbaImage, r: [u32; 4]) -> (f64, f64) {
    let mut v = Vec::new();
    for y in r[1]..r[3].min(img.height()) {
        for x in r[0]..r[2].min(img.width()) {
            let p = img.get_pixel(x, y).0;
            v.push(0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64);
        }
    }
    assert!(v.len() > 1000, "region {r:?} has {} pixels", v.len());
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (mean, (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt())
}

fn report(png: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(png.with_extension("json")).unwrap()).unwrap()
}

fn region(r: &serde_json::Value, key: &str) -> [u32; 4] {
    let v: Vec<u32> =
        r[key].as_array().unwrap().iter().map(|x| x.as_u64().unwrap() as u32).collect();
    [v[0], v[1], v[2], v[3]]
}

#[test]
fn viewer_switches_method_and_view_and_saves_a_screenshot() {
    let dir_guard = tmpdir("shot");
    let dir = dir_guard.path();
    let shot = dir.join("cornell.png");
    let scene = repo("scenes/cornell.toml");
    let o = under_xvfb(&[
        "view",
        scene.to_str().unwrap(),
        "--size",
        "64",
        "--frames",
        "5",
        "--at",
        "1:method=ss-restir",
        "--at",
        "2:camera=orbit",
        "--at",
        "3:view=disocclusion",
        "--screenshot",
        shot.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "shadel view failed:\n{stderr}");
    assert!(!stderr.contains("validation"), "validation messages:\n{stderr}");
    let r = report(&shot);
    assert_eq!(
        (r["method"].as_str(), r["view"].as_str(), r["frame"].as_u64()),
        (Some("ss-restir"), Some("disocclusion"), Some(4)),
        "{r}"
    );
    assert!(r["error"].is_null(), "the panel showed an error: {r}");
    assert!(r["rays"].as_u64().unwrap() > 0);
    let img = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(
        [img.width(), img.height()],
        [r["size"][0].as_u64().unwrap() as u32, r["size"][1].as_u64().unwrap() as u32]
    );
    let (render, panel) = (region(&r, "render_region"), region(&r, "panel_region"));
    assert!(render[2] <= panel[0], "render region {render:?} overlaps the panel {panel:?}");
    // Non-blank: the render region holds the dimmed Cornell box (walls, light), the panel text
    // and widgets on its background.
    for (name, rect) in [("render", render), ("panel", panel)] {
        let (mean, sd) = luma_stats(&img, rect);
        eprintln!("{name} region {rect:?}: mean luma {mean:.1}, sd {sd:.1}");
        assert!(sd > 4.0 && mean > 2.0, "{name} region is blank: mean {mean}, sd {sd}");
    }
}

#[test]
fn viewer_without_a_display_says_so() {
    let o = Command::new(env!("CARGO_BIN_EXE_shadel"))
        .args(["view", repo("scenes/cornell.toml").to_str().unwrap(), "--frames", "1"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(stderr.contains("no display") && stderr.contains("xvfb-run"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn viewer_rejects_bad_script_lines() {
    for (arg, want) in [
        ("1:method=rtx", "method `rtx`"),
        ("x:view=mip", "not a frame number"),
        ("2:view", "KEY=VALUE"),
        ("2:colour=red", "unknown setting"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_shadel"))
            .args(["view", "scenes/cornell.toml", "--frames", "3", "--at", arg])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && stderr.contains(want), "--at {arg}: {stderr}");
    }
}
