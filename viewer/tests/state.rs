//! The viewer's state without a window, on lavapipe with validation: every view of every method
//! through `Viewer::apply`, and what the views must show.

use shadel_engine::gpu::{GpuConfig, GpuContext};
use shadel_engine::render::Method;
use shadel_engine::scene::Scene;
use shadel_viewer::state::{Action, Settings, Viewer};
use shadel_viewer::views::{View, BACKGROUND};

fn cornell() -> Scene {
    Scene::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/cornell.toml")).unwrap()
}

#[test]
fn every_available_view_of_every_method_renders() {
    let ctx = GpuContext::new(&GpuConfig { validation: true, ..Default::default() }).unwrap();
    let scene = cornell();
    let mut v =
        Viewer::new(&ctx, scene.clone(), Settings::for_scene(&scene, Method::OsHtex, [40, 32]))
            .unwrap();
    for method in Method::ALL {
        v.apply(Action::Method(method)).unwrap();
        v.step().unwrap();
        // Covered pixels (os methods count them; the others leave the counter at 0).
        let covered = v.stats.covered_pixels as usize;
        for view in View::ALL {
            if view.available(method, v.gi()).is_err() {
                continue;
            }
            v.apply(Action::View(view)).unwrap();
            v.step().unwrap();
            assert!(v.error.is_none(), "{method} {view}: {:?}", v.error);
            let d = &v.display;
            assert!(
                d.width > 0 && d.rgba.len() == (d.width * d.height) as usize,
                "{method} {view}"
            );
            match view {
                // One value per covered pixel, background elsewhere.
                View::MipLevel | View::Charts => assert!(
                    covered > 100 && covered == d.rgba.iter().filter(|&&c| c != BACKGROUND).count(),
                    "{method} {view}: {covered} covered"
                ),
                // The camera has not moved since the last frame: only the first frame's pixels
                // (none here) or ss-restir's own rejections may be marked; os methods mark none.
                View::Disocclusion
                    if matches!(method, Method::OsHtex | Method::OsUv | Method::Pt) =>
                {
                    assert_eq!(
                        d.rgba.iter().filter(|&&c| c == [230, 40, 40, 255]).count(),
                        0,
                        "{method}: disocclusion with a still camera"
                    )
                }
                // Every shadel a pixel reads is resident (red would mean prez and the page table disagree).
                View::Shadels => {
                    assert_eq!(
                        d.rgba.iter().filter(|&&c| c == [255, 0, 0, 255]).count(),
                        0,
                        "{method}: a pixel's shadel is not resident"
                    );
                    let distinct: std::collections::HashSet<[u8; 4]> =
                        d.rgba.iter().copied().collect();
                    assert!(distinct.len() > 10, "{method}: {} slot colours", distinct.len());
                }
                View::PageTable => assert!(
                    d.rgba.iter().any(|&c| c != [12, 12, 14, 255]),
                    "{method}: an empty page table"
                ),
                _ => {}
            }
        }
        v.apply(Action::View(View::Render)).unwrap();
    }
    // Orbiting uncovers surface the last frame did not see: the disocclusion view marks it.
    v.apply(Action::Method(Method::OsHtex)).unwrap();
    v.apply(Action::View(View::Disocclusion)).unwrap();
    v.step().unwrap();
    v.apply(Action::Drag(glam::Vec2::new(0.15, 0.0))).unwrap();
    v.step().unwrap();
    let marked = v.display.rgba.iter().filter(|&&c| c == [230, 40, 40, 255]).count();
    assert!(
        marked > 0 && marked < v.display.rgba.len() / 2,
        "{marked} disoccluded pixels after a turn"
    );
    // A setting the scene cannot take keeps the old renderer and says why.
    let before = v.settings().clone();
    assert!(v
        .apply(Action::Set(shadel_engine::options::RenderOverrides {
            pool: Some(1),
            ..Default::default()
        }))
        .is_err());
    assert_eq!(v.settings(), &before);
    v.step().unwrap();
    assert!(ctx.canary().messages().is_empty(), "{:?}", ctx.canary().messages());
}
