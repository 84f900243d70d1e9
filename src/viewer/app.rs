//! The window's event loop: the surface, egui's input and painting, the face texture, script
//! steps, screenshots and frame times.

use std::collections::VecDeque;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::window::{Window, WindowId};

use crate::fsutil::write_atomically;
use crate::gpu::{self, Blit, Canvas, Gpu};
use crate::model::FactorModel;
use crate::rig::{FaceBasis, Rig};
use crate::scene::Scene;

use super::script::{Shot, Step};
use super::state::ViewerState;
use super::ui::{self, PanelState};
use super::{Options, ViewerError};

/// Frames left out of the frame-time statistics: start-up (pipeline and font-atlas creation).
const WARM_UP_FRAMES: usize = 5;

pub fn run(model: &FactorModel, rig: Rig, basis: FaceBasis, options: Options) -> Result<(), ViewerError> {
    // The camera is the preset's: framed to the face when the window opens.
    let placeholder =
        crate::gpu::Camera::framing(options.view, options.shot, glam::Vec3::ZERO, 1.0, f32::NEG_INFINITY, 1.0);
    let mut state = ViewerState::new(model, options.fps, placeholder);
    state.preset = Some(options.view);
    if let Some(track) = &options.track {
        state.load_track(track)?;
    }
    let event_loop = EventLoop::new().map_err(|e| ViewerError::Window(e.to_string()))?;
    let script =
        options.script.as_ref().map(|(_, s)| s.steps.iter().cloned().enumerate().collect()).unwrap_or_default();
    let mut app = App {
        pending: Some((rig, basis, state)),
        options,
        window: None,
        script,
        wait_frames: 0,
        error: None,
        repaint_at: None,
        times: FrameTimes::default(),
    };
    event_loop.run_app(&mut app).map_err(|e| ViewerError::Window(e.to_string()))?;
    if let Some(e) = app.error {
        return Err(e);
    }
    if app.options.frame_times {
        app.times.print(app.options.window);
    }
    Ok(())
}

struct App {
    /// The rig, basis and edited state until the window exists and the scene is built from them.
    pending: Option<(Rig, FaceBasis, ViewerState)>,
    options: Options,
    window: Option<Running>,
    /// Steps left, with their index in the script.
    script: VecDeque<(usize, Step)>,
    wait_frames: u32,
    error: Option<ViewerError>,
    repaint_at: Option<Instant>,
    times: FrameTimes,
}

/// Per-frame phases in milliseconds, for `--frame-times`.
#[derive(Default)]
struct FrameTimes {
    frames: usize,
    interval: Vec<f64>,
    ui: Vec<f64>,
    face: Vec<f64>,
    acquire: Vec<f64>,
    paint: Vec<f64>,
    total: Vec<f64>,
}

impl FrameTimes {
    /// Records one frame from the instants between its phases; the first frames are start-up.
    fn record(&mut self, interval: Duration, marks: [Instant; 5]) {
        self.frames += 1;
        if self.frames <= WARM_UP_FRAMES {
            return;
        }
        let ms = |a: Instant, b: Instant| b.duration_since(a).as_secs_f64() * 1e3;
        self.interval.push(interval.as_secs_f64() * 1e3);
        self.ui.push(ms(marks[0], marks[1]));
        self.face.push(ms(marks[1], marks[2]));
        self.acquire.push(ms(marks[2], marks[3]));
        self.paint.push(ms(marks[3], marks[4]));
        self.total.push(ms(marks[0], marks[4]));
    }

    fn print(&self, (w, h): (u32, u32)) {
        let stats = |v: &[f64]| {
            let mut s = v.to_vec();
            s.sort_by(f64::total_cmp);
            let mean = s.iter().sum::<f64>() / s.len().max(1) as f64;
            let at = |q: f64| s.get(((s.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(f64::NAN);
            format!("mean {mean:6.1} ms, median {:6.1} ms, p95 {:6.1} ms", at(0.5), at(0.95))
        };
        println!("viewer frames: {} at {w}×{h} after {WARM_UP_FRAMES} warm-up", self.total.len());
        let rate = 1e3 * self.interval.len() as f64 / self.interval.iter().sum::<f64>().max(f64::MIN_POSITIVE);
        println!("frames per second    {rate:.1}");
        println!("frame interval       {}", stats(&self.interval));
        println!("work per frame       {}", stats(&self.total));
        println!("  panels (egui)      {}", stats(&self.ui));
        println!("  face (GPU, waited) {}", stats(&self.face));
        println!("  surface acquire    {}", stats(&self.acquire));
        println!("  paint + present    {}", stats(&self.paint));
    }
}

/// Everything the face image depends on.
#[derive(Clone, PartialEq)]
struct FaceKey {
    values: Vec<f32>,
    channels: crate::anim::Channels,
    camera: crate::gpu::Camera,
    size: (u32, u32),
    overlay: Option<crate::scene::OverlayKind>,
}

/// On a CPU renderer (lavapipe), while a track plays and nobody touches the window, the panels
/// (whose playhead and readouts change every frame) are painted at most this often, and the face
/// every frame: rasterising egui's panels there costs more than the face (≈ 50 ms at 1280×720).
/// A GPU repaints them every frame.
const PANEL_INTERVAL_CPU: Duration = Duration::from_millis(250);

/// The panels painted into a transparent texture of the window's size, and when.
struct PanelLayer {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    blit: Blit,
    painted: Instant,
}

/// Everything that exists once the window is open.
struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    scene: Scene,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    /// Shows the face texture in its area of the frame, beneath the panels.
    blit: Blit,
    /// What the face texture shows now: a frame that changes only the panels does not redraw it.
    face_drawn: Option<FaceKey>,
    /// The panels as last painted, shown over the face every frame.
    panels: Option<PanelLayer>,
    /// How long the panels may go unpainted while a track plays (see [`PANEL_INTERVAL_CPU`]).
    panel_interval: Duration,
    /// Whether frames take copies: then the panels are copied in and the face blended beneath.
    copies: bool,
    state: ViewerState,
    panel: PanelState,
    last_frame: Instant,
    /// The face's area in the last frame: egui sizes its panels over the first frames, and a
    /// window screenshot waits until the area holds still (else it shows a band of nothing beside
    /// the side panel and the timeline half laid out).
    last_face_rect: Option<egui::Rect>,
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(running) => {
                running.window.request_redraw();
                self.window = Some(running);
            }
            Err(e) => {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(running) = self.window.as_mut() else { return };
        let response = running.egui_state.on_window_event(&running.window, &event);
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if size.width > 0 && size.height > 0 {
                    running.config.width = size.width;
                    running.config.height = size.height;
                    running.surface.configure(&running.gpu.device, &running.config);
                }
                running.window.request_redraw();
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.frame(event_loop) {
                    self.error = Some(e);
                    event_loop.exit();
                }
            }
            _ if response.repaint => running.window.request_redraw(),
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let Some(running) = self.window.as_ref() else { return };
        match self.repaint_at {
            Some(at) if at <= Instant::now() => {
                self.repaint_at = None;
                running.window.request_redraw();
            }
            Some(at) => event_loop.set_control_flow(ControlFlow::WaitUntil(at)),
            None => event_loop.set_control_flow(ControlFlow::Wait),
        }
    }
}

impl App {
    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<Running, ViewerError> {
        let window_error = |e: &dyn std::fmt::Display| ViewerError::Window(e.to_string());
        let (width, height) = self.options.window;
        let attributes = Window::default_attributes()
            .with_title("facefactor")
            .with_inner_size(winit::dpi::PhysicalSize::new(width, height));
        let window = Arc::new(event_loop.create_window(attributes).map_err(|e| window_error(&e))?);
        let display = Box::new(event_loop.owned_display_handle());
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle(display));
        let surface = instance.create_surface(window.clone()).map_err(|e| window_error(&e))?;
        let gpu = Gpu::for_surface(&instance, &surface)?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&gpu.adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| ViewerError::Window(format!("{} cannot present to this window", gpu.describe())))?;
        let formats = surface.get_capabilities(&gpu.adapter).formats;
        // egui blends in sRGB-encoded values and writes them to a plain (not sRGB) surface.
        if let Some(&plain) = formats.iter().find(|f| !f.is_srgb()) {
            config.format = plain;
        }
        // Where the surface takes copies, the panels' layer is copied into each frame and the face
        // blended beneath it, instead of a full-frame blended blit.
        let copies = surface.get_capabilities(&gpu.adapter).usages.contains(wgpu::TextureUsages::COPY_DST);
        config.usage = wgpu::TextureUsages::RENDER_ATTACHMENT
            | if copies { wgpu::TextureUsages::COPY_DST } else { wgpu::TextureUsages::empty() };
        config.present_mode = wgpu::PresentMode::AutoVsync;
        surface.configure(&gpu.device, &config);

        let cpu = gpu.is_cpu();
        let samples = self.options.msaa.unwrap_or(if cpu { 1 } else { 4 });
        let (rig, basis, mut state) = self.pending.take().expect("the scene is built once");
        let mut scene = Scene::new(&gpu, rig, basis, samples);
        scene.gaze = self.options.gaze;
        scene.shot = self.options.shot;
        scene.renderer.set_key_shadow(&gpu, self.options.shadows);
        eprintln!("viewer: {} ({samples} sample{} per pixel)", gpu.describe(), if samples > 1 { "s" } else { "" });

        state.camera = scene.camera(self.options.view, (width, height));
        let panel = PanelState::new(&state);
        let egui_ctx = egui::Context::default();
        let max_side = gpu.device.limits().max_texture_dimension_2d as usize;
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(max_side),
        );
        let egui_renderer = egui_wgpu::Renderer::new(&gpu.device, config.format, egui_wgpu::RendererOptions::default());
        let blit = if copies { Blit::under(&gpu, config.format) } else { Blit::new(&gpu, config.format) };
        Ok(Running {
            window,
            surface,
            config,
            gpu,
            scene,
            egui_ctx,
            egui_state,
            egui_renderer,
            blit,
            face_drawn: None,
            last_face_rect: None,
            panels: None,
            panel_interval: if cpu { PANEL_INTERVAL_CPU } else { Duration::ZERO },
            copies,
            state,
            panel,
            last_frame: Instant::now(),
        })
    }

    /// Runs the script's steps due this frame; returns a screenshot to take and whether to quit.
    fn script_steps(&mut self) -> Result<(Option<Shot>, bool), ViewerError> {
        if self.wait_frames > 0 {
            self.wait_frames -= 1;
            return Ok((None, false));
        }
        let running = self.window.as_mut().expect("frames run with a window");
        while let Some((index, step)) = self.script.pop_front() {
            match step {
                Step::Frames(n) => {
                    self.wait_frames = n.saturating_sub(1);
                    return Ok((None, false));
                }
                Step::Screenshot(shot) => return Ok((Some(shot), false)),
                Step::Quit => return Ok((None, true)),
                step => step.apply(&mut running.state).map_err(|error| ViewerError::Step {
                    script: self.options.script.as_ref().map_or_else(String::new, |s| s.0.clone()),
                    index: index + 1,
                    step: format!("{step:?}"),
                    error: Box::new(error),
                })?,
            }
        }
        Ok((None, false))
    }

    fn frame(&mut self, event_loop: &ActiveEventLoop) -> Result<(), ViewerError> {
        let start = Instant::now();
        let (mut shot, quit) = self.script_steps()?;
        let scripted = !self.script.is_empty() || self.wait_frames > 0;
        let background = self.options.background;
        let running = self.window.as_mut().expect("frames run with a window");
        let dt = start.duration_since(running.last_frame);
        running.last_frame = start;
        running.state.advance(dt.as_secs_f64());

        let input = running.egui_state.take_egui_input(&running.window);
        let touched = !input.events.is_empty();
        let held = running.scene.basis.held(&running.state.values);
        running.state.drawn = (held != running.state.values).then_some(held);
        let mut ui_output = None;
        let mut output = running.egui_ctx.run_ui(input, |ui| {
            ui_output = Some(ui::draw(ui, &mut running.state, &mut running.panel));
        });
        let ui_output = ui_output.expect("the UI ran");
        shot = shot.or(ui_output.shot);
        running.egui_state.handle_platform_output(&running.window, output.platform_output);
        let ppp = output.pixels_per_point;
        let jobs = running.egui_ctx.tessellate(std::mem::take(&mut output.shapes), ppp);
        let after_ui = Instant::now();

        // The face, at the physical size of the area the panels leave.
        let rect = ui_output.face_rect;
        let settled = running.last_face_rect.replace(rect) == Some(rect);
        if let Some(early) = shot.take_if(|s| !settled && matches!(s, Shot::Window(_))) {
            self.script.push_front((usize::MAX, Step::Screenshot(early)));
            running.window.request_redraw();
        }
        let face_size = ((rect.width() * ppp).round().max(1.0) as u32, (rect.height() * ppp).round().max(1.0) as u32);
        if let Some(view) = running.state.preset {
            running.state.camera = running.scene.camera(view, face_size);
        }
        let state = &running.state;
        let key = FaceKey {
            values: state.values.clone(),
            channels: state.channels_now(),
            camera: state.camera,
            size: face_size,
            overlay: state.overlay.clone(),
        };
        if running.face_drawn.as_ref() != Some(&key) {
            running.scene.channels = key.channels;
            let face = running.scene.draw(
                &running.gpu,
                &key.values,
                &key.camera,
                Canvas { size: face_size, background },
                key.overlay.as_ref(),
            )?;
            let view = if running.config.format.is_srgb() { face.decoded } else { face.encoded };
            let origin = [(rect.min.x * ppp).round().max(0.0) as u32, (rect.min.y * ppp).round().max(0.0) as u32];
            running.blit.set_source(&running.gpu, view, origin, [face_size.0, face_size.1]);
            running.face_drawn = Some(key);
            if self.options.frame_times {
                // Measured apart: wait for the GPU (lavapipe's threads) to finish the face.
                let _ = running.gpu.device.poll(wgpu::PollType::wait_indefinitely());
            }
        }
        let after_face = Instant::now();

        let device = &running.gpu.device;
        let mut textures = std::mem::take(&mut output.textures_delta);
        for (id, deltas) in textures.set.drain() {
            for delta in &deltas {
                running.egui_renderer.update_texture(device, &running.gpu.queue, id, delta);
            }
        }
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [running.config.width, running.config.height],
            pixels_per_point: ppp,
        };
        let frame = match running.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) | wgpu::CurrentSurfaceTexture::Suboptimal(t) => Some(t),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                running.surface.configure(device, &running.config);
                None
            }
            _ => None,
        };
        let after_acquire = Instant::now();
        if let Some(frame) = frame {
            // A missing or resized layer is painted anyway (`paint` sees it stale).
            let due = running.panels.as_ref().is_some_and(|p| p.painted.elapsed() >= running.panel_interval);
            let repaint_panels = touched || !running.state.timeline.playing || shot.is_some() || due;
            running.paint(&frame.texture, &jobs, &screen, repaint_panels);
            if let Some(shot) = shot.take() {
                running.screenshot(&shot, &jobs, &screen, background)?;
            }
            running.gpu.queue.present(frame);
        } else {
            // Nothing shown this frame: try the screenshot on the next one.
            if let Some(s) = shot.take() {
                self.script.push_front((usize::MAX, Step::Screenshot(s)));
            }
            running.window.request_redraw();
        }
        for id in textures.free.drain() {
            running.egui_renderer.free_texture(&id);
        }

        self.times.record(dt, [start, after_ui, after_face, after_acquire, Instant::now()]);
        if quit {
            event_loop.exit();
            return Ok(());
        }
        let repaint_delay =
            output.viewport_output.get(&egui::ViewportId::ROOT).map_or(Duration::MAX, |v| v.repaint_delay);
        if scripted || !self.script.is_empty() || running.state.timeline.playing || repaint_delay.is_zero() {
            running.window.request_redraw();
        } else if repaint_delay < Duration::from_secs(3600) {
            self.repaint_at = Some(Instant::now() + repaint_delay);
        }
        Ok(())
    }
}

impl Running {
    /// The face in its area and the panels over it (painted again into their transparent layer
    /// when `repaint_panels`, else as last painted), into `target`: the layer copied in and the
    /// face blended beneath it where frames take copies, else the face then the layer blended
    /// over it. Either way egui's premultiplied output composites as if painted straight on.
    fn paint(
        &mut self,
        target: &wgpu::Texture,
        jobs: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
        repaint_panels: bool,
    ) {
        let gpu = &self.gpu;
        let [width, height] = screen.size_in_pixels;
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        let mut extra = Vec::new();
        let stale =
            self.panels.as_ref().is_none_or(|p| p.texture.size().width != width || p.texture.size().height != height);
        if stale {
            let texture =
                self.frame_texture("panels", wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC);
            let layer_view = texture.create_view(&Default::default());
            let mut blit = Blit::over(gpu, self.config.format);
            blit.set_source(gpu, &layer_view, [0, 0], [width, height]);
            self.panels = Some(PanelLayer { texture, view: layer_view, blit, painted: Instant::now() });
        }
        let layer = self.panels.as_mut().expect("made above");
        if repaint_panels || stale {
            extra = self.egui_renderer.update_buffers(&gpu.device, &gpu.queue, &mut encoder, jobs, screen);
            let mut pass = begin_pass(&mut encoder, &layer.view, "egui panels", Some(wgpu::Color::TRANSPARENT));
            self.egui_renderer.render(&mut pass, jobs, screen);
            layer.painted = Instant::now();
        }
        let view = target.create_view(&Default::default());
        if self.copies {
            encoder.copy_texture_to_texture(
                layer.texture.as_image_copy(),
                target.as_image_copy(),
                wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            );
            let mut pass = begin_pass(&mut encoder, &view, "window", None);
            self.blit.draw(&mut pass, [width, height]);
        } else {
            let mut pass = begin_pass(&mut encoder, &view, "window", Some(wgpu::Color::BLACK));
            self.blit.draw(&mut pass, [width, height]);
            layer.blit.draw(&mut pass, [width, height]);
        }
        gpu.queue.submit(extra.into_iter().chain([encoder.finish()]));
    }

    /// A render target the size and format of the window's frames, with `usage` besides.
    fn frame_texture(&self, label: &str, usage: wgpu::TextureUsages) -> wgpu::Texture {
        self.gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: self.config.width, height: self.config.height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: self.config.format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | usage,
            view_formats: &[],
        })
    }

    /// The window as shown (painted again into a texture that can be read), or the face alone at
    /// a chosen size through the offscreen path, as `facefactor render` draws it.
    fn screenshot(
        &mut self,
        shot: &Shot,
        jobs: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
        background: gpu::Background,
    ) -> Result<(), ViewerError> {
        let image = match shot {
            Shot::Window(_) => {
                let texture = self
                    .frame_texture("window screenshot", wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::COPY_DST);
                self.paint(&texture, jobs, screen, true);
                gpu::read_texture(&self.gpu, &texture)?
            }
            &Shot::Sized { size: [w, h], .. } => {
                let state = &self.state;
                let camera = state.preset.map_or(state.camera, |v| self.scene.camera(v, (w, h)));
                self.scene.channels = state.channels_now();
                let pending = self.scene.submit_from(
                    &self.gpu,
                    &state.values,
                    &camera,
                    Canvas { size: (w, h), background },
                    state.overlay.as_ref(),
                )?;
                let image = self.scene.renderer.finish(&self.gpu, pending)?;
                // The face's target now has this size: draw it again at the window's next frame.
                self.face_drawn = None;
                image
            }
        };
        write_png(shot.path(), &image)?;
        self.state.status =
            format!("screenshot {}×{} saved to {}", image.width(), image.height(), shot.path().display());
        eprintln!("{}", self.state.status);
        Ok(())
    }
}

fn write_png(path: &Path, image: &image::RgbaImage) -> Result<(), ViewerError> {
    write_atomically(path, |w| {
        image.write_with_encoder(image::codecs::png::PngEncoder::new(w)).map_err(std::io::Error::other)
    })
    .map_err(|error| ViewerError::Io { path: path.into(), error })
}

/// A render pass on `view` that clears it to `clear`, or keeps what it holds.
fn begin_pass(
    encoder: &mut wgpu::CommandEncoder,
    view: &wgpu::TextureView,
    label: &str,
    clear: Option<wgpu::Color>,
) -> wgpu::RenderPass<'static> {
    let load = clear.map_or(wgpu::LoadOp::Load, wgpu::LoadOp::Clear);
    encoder
        .begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(label),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load, store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
        .forget_lifetime()
}
