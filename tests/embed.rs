//! `examples/embed.rs`, an engine that owns its Vulkan device and hands it to shadel, renders the
//! same image as `shadel render` of the same scene, size, seed and frame count (and the CLI the
//! same with and without the warm-up at creation).

mod common;

use std::process::Command;

/// Runs a binary of this workspace: the one the test build made next to this test (the build of
/// `cargo test`/`cargo nextest` compiles examples and the tool), else through `cargo run` in
/// this test's profile.
fn run(exe: &str, cargo_args: &[&str], args: &[&str]) -> std::process::Output {
    let built = std::env::current_exe()
        .ok()
        .and_then(|t| t.parent()?.parent().map(|d| d.join(exe)))
        .filter(|p| p.exists());
    let mut c = match built {
        Some(path) => Command::new(path),
        None => {
            let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
            c.args(["run", "--locked", "-q"]).args(cargo_args);
            if !cfg!(debug_assertions) {
                c.arg("--release");
            }
            c.arg("--");
            c
        }
    };
    c.current_dir(common::repo("")).args(args).env("SHADEL_VALIDATION", "1").output().unwrap()
}

fn load_exr(path: &std::path::Path) -> Vec<[f32; 4]> {
    shadel::engine::scene::exr_file::read_rgba(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .2
}

#[test]
fn embedded_renderer_matches_the_cli() {
    let dir = std::env::temp_dir().join(format!("shadel-embed-{}", std::process::id()));
    let (embed_out, cli_out) = (dir.join("embed"), dir.join("cli"));
    let e = run(
        "examples/embed",
        &["--example", "embed"],
        &["scenes/cornell.toml", embed_out.to_str().unwrap(), "3", "48"],
    );
    assert!(e.status.success(), "embed failed:\n{}", String::from_utf8_lossy(&e.stderr));
    let r = run(
        "shadel",
        &["-p", "shadel-tools", "--bin", "shadel"],
        &[
            "render",
            "scenes/cornell.toml",
            "--method",
            "os-htex",
            "--frames",
            "3",
            "--size",
            "48x48",
            "--out",
            cli_out.to_str().unwrap(),
        ],
    );
    assert!(r.status.success(), "shadel render failed:\n{}", String::from_utf8_lossy(&r.stderr));
    let (a, b) = (load_exr(&embed_out.join("frame.exr")), load_exr(&cli_out.join("frame.exr")));
    assert_eq!(a.len(), 48 * 48);
    let lit = b.iter().filter(|p| p[0] + p[1] + p[2] > 0.0).count();
    assert!(lit > a.len() / 2, "the CLI image is mostly black ({lit} lit pixels)");
    // Same device, same code, same seeds: the two processes compute the same floats.
    let differing = a.iter().zip(&b).filter(|(x, y)| x[..3] != y[..3]).count();
    assert_eq!(
        differing,
        0,
        "{differing} of {} pixels differ between the embedded renderer and the CLI",
        a.len()
    );
    // The warm-up at creation (zero-workgroup dispatches, histories zeroed) changes no pixel.
    let cold_out = dir.join("cold");
    let c = run(
        "shadel",
        &["-p", "shadel-tools", "--bin", "shadel"],
        &[
            "render",
            "scenes/cornell.toml",
            "--method",
            "os-htex",
            "--frames",
            "3",
            "--size",
            "48x48",
            "--warm-up=false",
            "--out",
            cold_out.to_str().unwrap(),
        ],
    );
    assert!(
        c.status.success(),
        "shadel render --warm-up=false failed:\n{}",
        String::from_utf8_lossy(&c.stderr)
    );
    let cold = load_exr(&cold_out.join("frame.exr"));
    let differing = cold.iter().zip(&b).filter(|(x, y)| x[..3] != y[..3]).count();
    assert_eq!(
        differing,
        0,
        "{differing} of {} pixels differ with and without the warm-up",
        b.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
