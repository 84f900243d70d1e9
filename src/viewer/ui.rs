//! The panels: factor sliders, view and overlay, screenshot and track files on the left; the
//! timeline with keys and curves at the bottom; the face in the middle, orbited with the mouse.

use std::path::PathBuf;

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};

use crate::anim::Interpolation;
use crate::gpu::View;
use crate::scene::OverlayKind;

use super::script::Shot;
use super::state::ViewerState;

/// Form fields of the panel that are not part of the edited state.
pub struct PanelState {
    shot_path: String,
    shot_window: bool,
    shot_size: [u32; 2],
    track_path: String,
    vector_factor: usize,
}

impl PanelState {
    pub fn new(state: &ViewerState) -> PanelState {
        PanelState {
            shot_path: "screenshot.png".into(),
            shot_window: true,
            shot_size: [1920, 1080],
            track_path: state.track_path.display().to_string(),
            vector_factor: 0,
        }
    }
}

/// What the frame must do after the panels: where the face goes, and a screenshot asked for.
pub struct UiOutput {
    pub face_rect: Rect,
    pub shot: Option<Shot>,
}

/// One colour per factor, for its curve and its slider's label.
fn factor_color(k: usize) -> Color32 {
    const PALETTE: [Color32; 8] = [
        Color32::from_rgb(230, 110, 80),
        Color32::from_rgb(240, 190, 70),
        Color32::from_rgb(120, 200, 110),
        Color32::from_rgb(90, 170, 240),
        Color32::from_rgb(200, 120, 230),
        Color32::from_rgb(80, 210, 200),
        Color32::from_rgb(240, 130, 170),
        Color32::from_rgb(180, 180, 180),
    ];
    PALETTE[k % PALETTE.len()]
}

pub fn draw(ui: &mut egui::Ui, state: &mut ViewerState, panel: &mut PanelState) -> UiOutput {
    if !ui.ctx().egui_wants_keyboard_input() {
        shortcuts(ui, state);
    }
    let mut shot = None;
    egui::Panel::left("factors").resizable(true).default_size(290.0).show(ui, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| {
            factor_sliders(ui, state);
            ui.separator();
            channel_sliders(ui, state);
            ui.separator();
            view_controls(ui, state, panel);
            ui.separator();
            shot = screenshot_controls(ui, panel);
            ui.separator();
            track_controls(ui, state, panel);
            ui.separator();
            ui.label(egui::RichText::new(&state.status).small());
        });
    });
    egui::Panel::bottom("timeline").resizable(false).show(ui, |ui| timeline(ui, state));
    let face_rect = egui::CentralPanel::no_frame().show(ui, |ui| face_view(ui, state)).inner;
    UiOutput { face_rect, shot }
}

/// Space play/pause, K add or update a key, ←/→ one frame, Page Up/Down the previous/next key,
/// Home/End the start/end.
fn shortcuts(ui: &egui::Ui, state: &mut ViewerState) {
    use egui::Key;
    let pressed = |key| ui.input(|i| i.key_pressed(key));
    let frame = 1.0 / state.timeline.fps;
    if pressed(Key::Space) {
        if state.timeline.playing { state.timeline.playing = false } else { state.play() }
    }
    if pressed(Key::K) {
        state.add_or_update_key();
    }
    for (key, step) in [(Key::ArrowLeft, -frame), (Key::ArrowRight, frame)] {
        if pressed(key) {
            state.set_time(state.timeline.snap(state.timeline.time_s + step));
        }
    }
    if pressed(Key::PageUp) {
        state.jump_to_key(false);
    }
    if pressed(Key::PageDown) {
        state.jump_to_key(true);
    }
    if pressed(Key::Home) {
        state.set_time(0.0);
    }
    if pressed(Key::End) {
        state.set_time(state.timeline.length_s);
    }
}

fn factor_sliders(ui: &mut egui::Ui, state: &mut ViewerState) {
    ui.heading("Factors (σ)");
    for k in 0..state.factors.len() {
        let info = &state.factors[k];
        ui.horizontal(|ui| {
            ui.label(egui::RichText::new(&info.name).strong().color(factor_color(k)));
            ui.label(if info.jaw { "jaw" } else { "lips" });
            ui.weak(format!("{:.1} % of variance", info.explained_pct));
        });
        ui.small(&info.label);
        ui.horizontal(|ui| {
            let range = state.ranges[k];
            let slider = egui::Slider::new(&mut state.values[k], -range..=range)
                .clamping(egui::SliderClamping::Never)
                .fixed_decimals(2);
            if ui.add(slider).on_hover_text("double-click: back to 0").double_clicked() {
                state.values[k] = 0.0;
            }
            ui.add(egui::DragValue::new(&mut state.ranges[k]).range(0.5..=20.0).speed(0.1).prefix("±"))
                .on_hover_text("the slider's range, σ");
        });
    }
    if let Some(drawn) = &state.drawn {
        let moved: Vec<String> = (0..drawn.len())
            .filter(|&k| drawn[k] != state.values[k])
            .map(|k| format!("{} {:.2}", state.factors[k].name, drawn[k]))
            .collect();
        ui.weak(format!("lips held at their contact: drawn with {}", moved.join(", "))).on_hover_text(
            "these values press the lips through each other; the lip factors are drawn as little \
             changed as lets them just meet (view --no-lip-contact draws the values exactly)",
        );
    }
    if ui.button("Reset all").clicked() {
        state.reset_all();
    }
}

/// The channels beside the factors, keyed with them (a channel at rest that nobody set is left
/// out of the keys, so the eyes stay on the camera).
fn channel_sliders(ui: &mut egui::Ui, state: &mut ViewerState) {
    egui::CollapsingHeader::new("Eyes and head").default_open(true).show(ui, |ui| {
        for (c, &(name, lo, hi)) in crate::anim::channels::CHANNELS.iter().enumerate() {
            ui.horizontal(|ui| {
                let slider = egui::Slider::new(&mut state.channel_values[c], lo as f32..=hi as f32)
                    .text(name)
                    .fixed_decimals(if hi <= 1.0 { 2 } else { 1 });
                if ui.add(slider).on_hover_text("double-click: back to rest").double_clicked() {
                    state.channel_values[c] = 0.0;
                }
            });
        }
        ui.checkbox(&mut state.natural, "natural blinks and gaze while playing")
            .on_hover_text("as `sequence` draws them (seed 1), where the keys do not say");
    });
}

fn view_controls(ui: &mut egui::Ui, state: &mut ViewerState, panel: &mut PanelState) {
    ui.heading("View");
    ui.horizontal(|ui| {
        for (view, name) in [(View::Front, "Front"), (View::Profile, "Profile"), (View::ThreeQuarter, "Three-quarter")]
        {
            if ui.selectable_label(state.preset == Some(view), name).clicked() {
                state.preset = Some(view);
            }
        }
    });
    ui.small("drag: orbit · right or middle drag: pan · scroll: zoom");
    let names = state.names();
    if let Some(OverlayKind::Vectors(k)) = state.overlay {
        panel.vector_factor = k;
    }
    ui.horizontal(|ui| {
        ui.label("Overlay");
        ui.radio_value(&mut state.overlay, None, "none");
        ui.radio_value(&mut state.overlay, Some(OverlayKind::Markers), "markers");
        let vectors = Some(OverlayKind::Vectors(panel.vector_factor));
        ui.radio_value(&mut state.overlay, vectors, "±kσ of");
        let before = panel.vector_factor;
        egui::ComboBox::from_id_salt("vector factor").width(50.0).selected_text(&names[panel.vector_factor]).show_ui(
            ui,
            |ui| {
                for (k, name) in names.iter().enumerate() {
                    ui.selectable_value(&mut panel.vector_factor, k, name);
                }
            },
        );
        if panel.vector_factor != before {
            state.overlay = Some(OverlayKind::Vectors(panel.vector_factor));
        }
    });
}

fn screenshot_controls(ui: &mut egui::Ui, panel: &mut PanelState) -> Option<Shot> {
    ui.heading("Screenshot");
    ui.horizontal(|ui| {
        ui.radio_value(&mut panel.shot_window, true, "window");
        ui.radio_value(&mut panel.shot_window, false, "face at");
        ui.add_enabled(!panel.shot_window, egui::DragValue::new(&mut panel.shot_size[0]).range(16..=16384));
        ui.label("×");
        ui.add_enabled(!panel.shot_window, egui::DragValue::new(&mut panel.shot_size[1]).range(16..=16384));
    });
    let mut shot = None;
    ui.horizontal(|ui| {
        ui.text_edit_singleline(&mut panel.shot_path);
        if ui.button("Save PNG").clicked() {
            let path = PathBuf::from(&panel.shot_path);
            shot =
                Some(if panel.shot_window { Shot::Window(path) } else { Shot::Sized { path, size: panel.shot_size } });
        }
    });
    shot
}

fn track_controls(ui: &mut egui::Ui, state: &mut ViewerState, panel: &mut PanelState) {
    ui.heading("Track");
    ui.text_edit_singleline(&mut panel.track_path);
    ui.horizontal(|ui| {
        let path = PathBuf::from(&panel.track_path);
        let saved = ui.button("Save").on_hover_text("keyframe JSON, as `facefactor sequence --track` reads");
        let loaded = ui.button("Load").on_hover_text("keyframe JSON or a scores CSV");
        let result = if saved.clicked() {
            state.save_track(&path)
        } else if loaded.clicked() {
            state.load_track(&path)
        } else {
            Ok(())
        };
        if let Err(e) = result {
            state.status = format!("error: {e}");
        }
    });
}

fn timeline(ui: &mut egui::Ui, state: &mut ViewerState) {
    ui.horizontal(|ui| {
        let playing = state.timeline.playing;
        if ui.button(if playing { "Pause" } else { "Play" }).clicked() {
            if playing { state.timeline.playing = false } else { state.play() }
        }
        ui.checkbox(&mut state.timeline.looping, "loop");
        ui.add(egui::DragValue::new(&mut state.timeline.speed).range(0.05..=8.0).speed(0.01).suffix("×"));
        ui.separator();
        if ui.button("< key").clicked() {
            state.jump_to_key(false);
        }
        if ui.button("key >").clicked() {
            state.jump_to_key(true);
        }
        let here = state.key_here().is_some();
        if ui.button(if here { "Update key" } else { "Add key" }).clicked() {
            state.add_or_update_key();
        }
        if ui.add_enabled(here, egui::Button::new("Delete key")).clicked() {
            state.delete_key();
        }
        egui::ComboBox::from_id_salt("interpolation")
            .selected_text(format!("{:?}", state.interpolation).to_lowercase())
            .show_ui(ui, |ui| {
                for i in [Interpolation::Smooth, Interpolation::Linear, Interpolation::Step] {
                    ui.selectable_value(&mut state.interpolation, i, format!("{i:?}").to_lowercase());
                }
            });
    });
    ui.horizontal(|ui| {
        let t = &state.timeline;
        ui.monospace(format!("{:7.3} s  frame {:>5} / {} at {} fps", t.time_s, t.frame(), t.frame_count() - 1, t.fps));
        ui.label("length");
        let min_length = state.keys().last().map_or(0.1, |k| k.time.max(0.1));
        ui.add(egui::DragValue::new(&mut state.timeline.length_s).range(min_length..=3600.0).speed(0.05).suffix(" s"));
    });
    timeline_canvas(ui, state);
}

/// The timeline strip: a curve per factor (σ against time), the keys, the playhead; click or
/// drag to scrub.
fn timeline_canvas(ui: &mut egui::Ui, state: &mut ViewerState) {
    let (rect, response) = ui.allocate_exact_size(Vec2::new(ui.available_width(), 120.0), Sense::click_and_drag());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, Color32::from_gray(22));
    let length = state.timeline.length_s.max(1e-6);
    let range = state.ranges.iter().copied().fold(1.0f32, f32::max) as f64;
    let x_of = |t: f64| rect.left() + (t / length) as f32 * rect.width();
    let y_of = |v: f64| rect.center().y - (v / range) as f32 * rect.height() * 0.5;
    painter.line_segment(
        [Pos2::new(rect.left(), y_of(0.0)), Pos2::new(rect.right(), y_of(0.0))],
        Stroke::new(1.0, Color32::from_gray(60)),
    );
    // A point every few pixels: the curves look the same, and each segment is triangles that a
    // CPU renderer rasterises on every repaint of the panels.
    const PIXELS_PER_POINT: f32 = 4.0;
    let columns = (rect.width() / PIXELS_PER_POINT).max(2.0) as usize;
    let samples: Vec<Option<Vec<f64>>> =
        (0..=columns).map(|i| state.track_values_at(length * i as f64 / columns as f64)).collect();
    for k in 0..state.factors.len() {
        let points: Vec<Pos2> = samples
            .iter()
            .enumerate()
            .filter_map(|(i, v)| {
                v.as_ref().map(|v| Pos2::new(rect.left() + i as f32 * rect.width() / columns as f32, y_of(v[k])))
            })
            .collect();
        if points.len() > 1 {
            painter.add(egui::Shape::line(points, Stroke::new(1.5, factor_color(k))));
        }
    }
    for key in state.keys() {
        let x = x_of(key.time);
        painter.line_segment(
            [Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())],
            Stroke::new(1.0, Color32::from_gray(110)),
        );
        let y = rect.bottom() - 6.0;
        let diamond = vec![Pos2::new(x, y - 5.0), Pos2::new(x + 5.0, y), Pos2::new(x, y + 5.0), Pos2::new(x - 5.0, y)];
        painter.add(egui::Shape::convex_polygon(diamond, Color32::from_rgb(250, 220, 90), Stroke::NONE));
    }
    let x = x_of(state.timeline.time_s);
    painter.line_segment([Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())], Stroke::new(2.0, Color32::WHITE));
    if let Some(pos) = response.interact_pointer_pos().filter(|_| response.clicked() || response.dragged()) {
        let t = ((pos.x - rect.left()) / rect.width()).clamp(0.0, 1.0) as f64 * length;
        state.set_time(state.timeline.snap(t));
    }
}

/// The area the panels leave, where the window shows the face; the mouse there moves the camera.
fn face_view(ui: &mut egui::Ui, state: &mut ViewerState) -> Rect {
    let rect = ui.max_rect();
    let response = ui.allocate_rect(rect, Sense::click_and_drag());
    let camera = &mut state.camera;
    let delta = response.drag_delta();
    if response.dragged_by(egui::PointerButton::Primary) && delta != Vec2::ZERO {
        camera.yaw -= delta.x * 0.01;
        camera.pitch = (camera.pitch + delta.y * 0.01).clamp(-1.5, 1.5);
        state.preset = None;
    } else if (response.dragged_by(egui::PointerButton::Secondary) || response.dragged_by(egui::PointerButton::Middle))
        && delta != Vec2::ZERO
    {
        // One pixel of drag moves the target by one pixel's worth of the view at its distance.
        let per_px = 2.0 * camera.distance * (camera.fov_y / 2.0).tan() / rect.height().max(1.0);
        let forward = (camera.target - camera.eye()).normalize();
        let right = forward.cross(glam::Vec3::Y).normalize();
        let up = right.cross(forward);
        camera.target += (-right * delta.x + up * delta.y) * per_px;
        state.preset = None;
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            camera.distance *= (-scroll * 0.002).exp();
            state.preset = None;
        }
    }
    rect
}
