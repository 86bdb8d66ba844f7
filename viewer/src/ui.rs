//! The egui panel: settings, statistics, per-node GPU times and memory. It reads the
//! [`Viewer`] and returns what the user changed as [`Action`]s; it never changes the viewer
//! itself.

use egui::{Color32, RichText};
use shadel_engine::options::{Bias, DirectLight, RenderOverrides};
use shadel_engine::render::{Method, RenderOptions};

use crate::camera::CameraMode;
use crate::state::{Action, Viewer};
use crate::views::View;

/// Logical width of the panel (points).
pub const PANEL_WIDTH: f32 = 340.0;

/// What the panel asks of the window besides actions.
#[derive(Default)]
pub struct PanelRequests {
    pub actions: Vec<crate::state::Action>,
    pub screenshot: bool,
}

/// Draws the side panel.
pub fn panel(root: &mut egui::Ui, v: &Viewer) -> PanelRequests {
    let mut req = PanelRequests::default();
    let s = v.settings().clone();
    egui::Panel::right("panel").exact_size(PANEL_WIDTH).resizable(false).show(root, |ui| {
        ui.spacing_mut().slider_width = 100.0;
        egui::ScrollArea::vertical().auto_shrink([false, false]).show(ui, |ui| {
            ui.heading(format!("shadel · {}", v.scene.name));
            if let Some(e) = &v.error {
                ui.colored_label(Color32::from_rgb(255, 110, 90), e);
            }
            egui::Grid::new("settings").num_columns(2).show(ui, |ui| {
                ui.label("method");
                egui::ComboBox::from_id_salt("method").selected_text(s.method.name()).show_ui(
                    ui,
                    |ui| {
                        for m in Method::ALL {
                            if ui.selectable_label(s.method == m, m.name()).clicked()
                                && m != s.method
                            {
                                req.actions.push(Action::Method(m));
                            }
                        }
                    },
                );
                ui.end_row();
                ui.label("view");
                egui::ComboBox::from_id_salt("view").selected_text(s.view.label()).show_ui(
                    ui,
                    |ui| {
                        for view in View::ALL {
                            let available = view.available(s.method, v.gi());
                            let r = ui.add_enabled(
                                available.is_ok(),
                                egui::Button::selectable(s.view == view, view.label()),
                            );
                            let r = match available {
                                Err(why) => r.on_disabled_hover_text(why),
                                Ok(()) => r,
                            };
                            if r.clicked() && view != s.view {
                                req.actions.push(Action::View(view));
                            }
                        }
                    },
                );
                ui.end_row();
                ui.label("camera");
                ui.horizontal(|ui| {
                    for mode in CameraMode::ALL {
                        if mode == CameraMode::Path && v.scene.camera_path.is_empty() {
                            continue;
                        }
                        if ui.selectable_label(v.camera.mode == mode, mode.name()).clicked() {
                            req.actions.push(Action::Camera(mode));
                        }
                    }
                });
                ui.end_row();
                if !v.scene.animation.is_empty() || !v.scene.camera_path.is_empty() {
                    ui.label("animation");
                    if ui.button(if s.playing { "⏸ pause" } else { "▶ play" }).clicked() {
                        req.actions.push(Action::Play(!s.playing));
                    }
                    ui.end_row();
                }
                // What the renderer runs with: the scene's settings and the changes on top.
                let o = s
                    .options(&v.scene)
                    .unwrap_or_else(|_| RenderOptions::for_scene(&v.scene, s.method));
                let mut int = |ui: &mut egui::Ui,
                               label: &str,
                               value: u32,
                               range: std::ops::RangeInclusive<u32>,
                               make: fn(u32) -> Action| {
                    ui.label(label);
                    let mut x = value;
                    if ui.add(egui::Slider::new(&mut x, range)).changed() && x != value {
                        req.actions.push(make(x));
                    }
                    ui.end_row();
                };
                let set = |o: RenderOverrides| Action::Set(o);
                int(ui, "bounces", o.bounces, 0..=4, |x| {
                    Action::Set(RenderOverrides { bounces: Some(x), ..Default::default() })
                });
                int(ui, "samples", o.samples, 1..=8, |x| {
                    Action::Set(RenderOverrides { samples: Some(x), ..Default::default() })
                });
                int(ui, "shade interval", o.os_htex.shade_interval, 1..=8, |x| {
                    Action::Set(RenderOverrides { shade_interval: Some(x), ..Default::default() })
                });
                int(ui, "neighbours", o.restir.spatial, 0..=8, |x| {
                    Action::Set(RenderOverrides { spatial: Some(x), ..Default::default() })
                });
                int(ui, "M cap", o.restir.m_cap, 1..=64, |x| {
                    Action::Set(RenderOverrides { m_cap: Some(x), ..Default::default() })
                });
                int(
                    ui,
                    "radius (0: auto)",
                    s.render.spatial_radius.unwrap_or(0),
                    0..=64,
                    |r| match r {
                        0 => Action::Reset("spatial_radius".into()),
                        r => Action::Set(RenderOverrides {
                            spatial_radius: Some(r),
                            ..Default::default()
                        }),
                    },
                );
                int(ui, "pool (0: auto)", s.render.pool.unwrap_or(0), 0..=65536, |p| match p {
                    0 => Action::Reset("pool".into()),
                    p => Action::Set(RenderOverrides { pool: Some(p), ..Default::default() }),
                });
                ui.label("bias");
                let mut basic = o.restir.bias_basic;
                if ui.checkbox(&mut basic, "basic").on_hover_text("ReSTIR bias correction: basic (RTXDI); off: none (1/M)").changed() {
                    req.actions.push(set(RenderOverrides {
                        bias: Some(if basic { Bias::Basic } else { Bias::None }),
                        ..Default::default()
                    }));
                }
                ui.end_row();
                ui.label("denoise");
                let mut denoise = o.denoise;
                let can = s.method.has_denoiser();
                if ui
                    .add_enabled(can, egui::Checkbox::new(&mut denoise, "on"))
                    .on_hover_text("accumulate each texel over frames and filter across texels through the mesh (os-htex)")
                    .on_disabled_hover_text("this method has no denoiser yet")
                    .changed()
                {
                    req.actions
                        .push(set(RenderOverrides { denoise: Some(denoise), ..Default::default() }));
                }
                ui.end_row();
                ui.label("mip filter");
                let mut tri = o.os_htex.trilinear;
                if ui.checkbox(&mut tri, "trilinear").on_hover_text("mark and filter two mip levels (off: the nearest level)").changed() {
                    req.actions
                        .push(set(RenderOverrides { trilinear: Some(tri), ..Default::default() }));
                }
                ui.end_row();
                ui.label("coarse pixels");
                let mut coarse = o.os_htex.coarse_stochastic;
                if ui.checkbox(&mut coarse, "one tap").on_hover_text("past an object's coarsest level, read one filter tap drawn by weight (off: the whole filter)").changed() {
                    req.actions.push(set(RenderOverrides {
                        coarse_stochastic: Some(coarse),
                        ..Default::default()
                    }));
                }
                ui.end_row();
                ui.label("direct light");
                let current = o.os_htex.direct_light;
                let name = |d: DirectLight| match d {
                    DirectLight::Auto => "auto (pixel when still)",
                    DirectLight::Texel => "per texel",
                    DirectLight::Pixel => "per pixel",
                };
                // What `auto` chose for the frame shown.
                let shown = match (current, v.direct_light_per_pixel()) {
                    (DirectLight::Auto, Some(true)) => "auto: per pixel now",
                    (DirectLight::Auto, Some(false)) => "auto: per texel now",
                    (d, _) => name(d),
                };
                egui::ComboBox::from_id_salt("direct light").selected_text(shown).show_ui(
                    ui,
                    |ui| {
                        for d in [DirectLight::Auto, DirectLight::Texel, DirectLight::Pixel] {
                            if ui.selectable_label(d == current, name(d)).clicked() && d != current {
                                req.actions.push(set(RenderOverrides {
                                    direct_light: Some(d),
                                    ..Default::default()
                                }));
                            }
                        }
                    },
                );
                ui.end_row();
                ui.label("lod bias");
                let mut bias = o.os_htex.lod_bias;
                if ui.add(egui::Slider::new(&mut bias, -3.0..=2.0).step_by(0.25)).changed()
                    && bias != o.os_htex.lod_bias
                {
                    req.actions
                        .push(set(RenderOverrides { lod_bias: Some(bias), ..Default::default() }));
                }
                ui.end_row();
                ui.label("exposure");
                let mut exposure = s.exposure;
                if ui.add(egui::Slider::new(&mut exposure, 0.05..=16.0).logarithmic(true)).changed()
                {
                    req.actions.push(Action::Exposure(exposure));
                }
                ui.end_row();
                ui.label("accumulate");
                let mut acc = s.accumulate;
                if ui.checkbox(&mut acc, format!("{} frames", v.accumulated())).changed() {
                    req.actions.push(Action::Accumulate(acc));
                }
                ui.end_row();
            });
            if ui.button("📷 screenshot (F12)").clicked() {
                req.screenshot = true;
            }
            ui.separator();
            statistics(ui, v);
        });
    });
    req
}

fn statistics(ui: &mut egui::Ui, v: &Viewer) {
    let st = &v.stats;
    let [w, h] = v.settings().size;
    egui::Grid::new("stats").num_columns(2).show(ui, |ui| {
        let mut row = |k: &str, val: String| {
            ui.label(k);
            ui.label(RichText::new(val).monospace());
            ui.end_row();
        };
        row("render size", format!("{w}×{h}"));
        row("frame (GPU)", format!("{:.2} ms (mean {:.2})", st.last_ms, st.frame_ms.get()));
        if let Some(wu) = st.warmup_ms {
            row("first frame", format!("{wu:.1} ms (not in means)"));
        }
        row(
            "rays / frame",
            format!("{} ({:.1} / pixel)", st.rays, st.rays as f64 / (w * h) as f64),
        );
        if st.capacity > 0 {
            row(
                "pool use",
                format!(
                    "{} / {} slots ({:.0} %)",
                    st.allocated,
                    st.capacity,
                    100.0 * st.allocated as f64 / st.capacity as f64
                ),
            );
            row("over-shading", format!("{:.2} texels / pixel", st.over_shading()));
            row("remap bias", format!("{}", st.bias));
        }
    });
    ui.separator();
    ui.label(RichText::new("GPU time per node (mean, warm-up excluded)").strong());
    let max = st.nodes.iter().map(|(_, m)| m.get()).fold(1e-6, f64::max);
    // The costliest first; nodes under 0.5 % of the frame (idle remap rounds) are summed.
    let mut nodes: Vec<&(String, crate::state::Mean)> =
        st.nodes.iter().filter(|(_, m)| m.count > 0).collect();
    nodes.sort_by(|a, b| b.1.get().total_cmp(&a.1.get()));
    let total: f64 = nodes.iter().map(|(_, m)| m.get()).sum();
    let (big, small): (Vec<_>, Vec<_>) =
        nodes.into_iter().partition(|(_, m)| m.get() >= 0.005 * total);
    if !small.is_empty() {
        ui.label(
            RichText::new(format!(
                "{} nodes under 0.5 %: {:.2} ms together",
                small.len(),
                small.iter().map(|(_, m)| m.get()).sum::<f64>()
            ))
            .size(11.0),
        );
    }
    for (name, m) in big {
        let ms = m.get();
        ui.horizontal(|ui| {
            let (rect, _) = ui.allocate_exact_size(egui::vec2(110.0, 14.0), egui::Sense::hover());
            let bar = egui::Rect::from_min_size(
                rect.min,
                egui::vec2((rect.width() as f64 * ms / max) as f32, rect.height()),
            );
            ui.painter().rect_filled(rect, 2.0, Color32::from_gray(40));
            ui.painter().rect_filled(bar, 2.0, Color32::from_rgb(90, 160, 230));
            ui.label(RichText::new(format!("{ms:7.2} ms {name}")).monospace().size(11.0));
        });
    }
    ui.separator();
    egui::CollapsingHeader::new("memory by resource").default_open(false).show(ui, |ui| {
        let mut rows: Vec<(String, u64)> = st.memory.graph.clone();
        let sc = &st.memory.scene;
        for (name, bytes) in [
            ("scene: acceleration", sc.acceleration),
            ("scene: geometry", sc.geometry),
            ("scene: textures", sc.textures),
            ("scene: Htex tables", sc.htex),
            ("scene: UV tables", sc.uv),
        ] {
            if bytes > 0 {
                rows.push((name.into(), bytes));
            }
        }
        rows.sort_by_key(|row| std::cmp::Reverse(row.1));
        for (name, bytes) in rows {
            ui.label(
                RichText::new(format!("{:9.2} MiB  {name}", bytes as f64 / (1 << 20) as f64))
                    .monospace()
                    .size(11.0),
            );
        }
    });
}

/// The render region (everything left of the panel): the current view's image, fitted and
/// centred; drags, scrolls and fly keys over it become camera actions. Returns the image's
/// rectangle in points.
pub fn render_region(
    root: &mut egui::Ui,
    v: &Viewer,
    texture: &egui::TextureHandle,
    req: &mut PanelRequests,
) -> egui::Rect {
    let ctx = root.ctx().clone();
    let mut shown = egui::Rect::NOTHING;
    egui::CentralPanel::default().frame(egui::Frame::NONE.fill(Color32::from_gray(10))).show(
        root,
        |ui| {
            let area = ui.available_rect_before_wrap();
            let [w, h] = [v.display.width.max(1) as f32, v.display.height.max(1) as f32];
            let scale = (area.width() / w).min(area.height() / h);
            shown = egui::Rect::from_center_size(area.center(), egui::vec2(w * scale, h * scale));
            let response = ui.put(
                shown,
                egui::Image::new((texture.id(), shown.size())).sense(egui::Sense::click_and_drag()),
            );
            if response.dragged() {
                let d = response.drag_delta();
                req.actions
                    .push(Action::Drag(glam::Vec2::new(d.x / shown.width(), d.y / shown.height())));
            }
            if response.hovered() {
                let scroll = ui.input(|i| i.smooth_scroll_delta.y);
                if scroll != 0.0 {
                    req.actions.push(Action::Scroll(scroll / 50.0));
                }
            }
        },
    );
    if !ctx.egui_wants_keyboard_input() {
        use egui::Key;
        let (axes, dt, shot) = ctx.input(|i| {
            let k = |a: Key, b: Key| i.key_down(a) as i32 as f32 - i.key_down(b) as i32 as f32;
            (
                glam::Vec3::new(k(Key::D, Key::A), k(Key::E, Key::Q), k(Key::W, Key::S)),
                i.stable_dt.min(0.1),
                i.key_pressed(Key::F12),
            )
        });
        if axes != glam::Vec3::ZERO {
            req.actions.push(Action::Fly(axes, dt));
        }
        req.screenshot |= shot;
    }
    shown
}
