//! The face commands: rig evaluation and rendering.

use std::path::Path;

use anyhow::{Context, Result, bail};

use facefactor::anim::{Channels, channels};
use facefactor::fsutil::write_atomically;
use facefactor::gpu::{Canvas, Gpu, View};
use facefactor::model::FactorModel;
use facefactor::rig::{self, Rig, eval};
use facefactor::scene::{OverlayKind, Scene};

use super::inputs::{
    ContactArgs, PriorArgs, antialiasing, checked_ridge, driven, load_or_default_rig, load_rig, read_shape,
    read_shapes, shape_name,
};
use super::{RenderArgs, RigEvalArgs};

pub fn rig_eval(args: &RigEvalArgs) -> Result<()> {
    let rig = load_rig(&args.mesh, &args.binding)?;
    let ridge = checked_ridge(args.prior_ridge)?;
    let prior_shapes = read_shapes(&rig, &args.prior)?;
    let prior = (!prior_shapes.is_empty()).then(|| rig::ShapePrior::new(&rig.mesh, prior_shapes, ridge));
    let mut rows = Vec::new();
    for path in &args.shape {
        let positions = read_shape(&rig, path)?;
        let name = shape_name(path);
        let plain = eval::evaluate(&rig, &name, &positions, args.method, None);
        let with_prior = prior.as_ref().map(|p| eval::evaluate(&rig, &name, &positions, args.method, Some(p)));
        rows.push((plain, with_prior));
    }
    let units = rig.binding.units.symbol();
    if args.json {
        let shapes: Vec<serde_json::Value> = rows
            .iter()
            .map(|(plain, with_prior)| {
                let mut s = serde_json::to_value(plain).expect("plain data");
                if let Some(p) = with_prior {
                    s["with_prior"] = serde_json::json!({ "relative_rms": p.relative_rms, "max_error": p.max_error });
                }
                s
            })
            .collect();
        let mut out = serde_json::json!({ "method": args.method, "shapes": shapes });
        if let Some(p) = &prior {
            out["prior"] = serde_json::json!({ "shapes": p.names, "ridge": p.ridge });
        }
        println!("{out}");
    } else if prior.is_some() {
        println!(
            "{:<20} {:>12} {:>14} {:>12} {:>14}",
            "shape",
            "relative RMS",
            format!("max error {units}"),
            "with prior",
            format!("max error {units}")
        );
        for (s, p) in &rows {
            let p = p.as_ref().expect("scored with the prior");
            println!(
                "{:<20} {:>12} {:>14.3} {:>12} {:>14.3}",
                s.name,
                rms_text(s.relative_rms),
                s.max_error,
                rms_text(p.relative_rms),
                p.max_error
            );
        }
    } else {
        println!("{:<20} {:>12} {:>14}", "shape", "relative RMS", format!("max error {units}"));
        for (s, _) in &rows {
            println!("{:<20} {:>12} {:>14.3}", s.name, rms_text(s.relative_rms), s.max_error);
        }
    }
    if !args.json {
        for (s, _) in rows.iter().filter(|(s, _)| !s.relative_rms.is_finite()) {
            println!("{}: the shape does not move (it equals the rest mesh): no relative error", s.name);
        }
    }
    Ok(())
}

/// A relative RMS as the table shows it: a shape that does not move has none.
fn rms_text(relative_rms: f64) -> String {
    if relative_rms.is_finite() { format!("{relative_rms:.3}") } else { "—".into() }
}

/// `f1=2,f4=-1` → values in the model's factor order.
pub fn parse_factor_values(text: &str, model: &FactorModel) -> Result<(Vec<f32>, Channels)> {
    let mut values = vec![0.0f32; model.factors.len()];
    let mut channels = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (name, value) = item.split_once('=').with_context(|| format!("`{item}` is not NAME=VALUE"))?;
        let name = name.trim();
        let factor = model.factors.iter().position(|f| f.name == name);
        if factor.is_none() && !channels::is_channel(name) {
            let names: Vec<&str> = model.factors.iter().map(|f| f.name.as_str()).collect();
            let all: Vec<&str> = channels::CHANNELS.iter().map(|(n, ..)| *n).collect();
            bail!(
                "the model has no factor `{name}` (it has {}; the channels are {})",
                names.join(", "),
                all.join(", ")
            );
        }
        let bound = facefactor::anim::MAX_SIGMA;
        let v = value.trim().parse::<f64>().ok().filter(|v| v.is_finite() && v.abs() <= bound).with_context(|| {
            format!("`{value}` in `{item}` is not a finite value (factors: a number of σ from -{bound} to {bound})")
        })?;
        match factor {
            Some(k) => values[k] = v as f32,
            None => {
                channels::check(name, v).map_err(|e| anyhow::anyhow!("`{item}`: {e}"))?;
                channels.push((name, v));
            }
        }
    }
    Ok((values, Channels::from_named(channels)))
}

/// `markers` or `vectors:f4`.
pub fn parse_overlay(text: &str, model: &FactorModel) -> Result<OverlayKind> {
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    OverlayKind::parse(text, &names).map_err(|e| anyhow::anyhow!("--overlay: {e}"))
}

/// The renderer deforms a mesh with as many factors as its basis fits one GPU storage binding
/// (about 150 on a 50,000-vertex head); say so before the buffers are made.
fn check_renderable(gpu: &Gpu, model: &FactorModel, vertices: usize) -> Result<()> {
    let max = facefactor::gpu::max_factors(gpu, vertices);
    if model.factors.len() > max {
        anyhow::bail!(
            "the model has {} factors; this GPU deforms a mesh of {vertices} vertices with at most {max} (refit with fewer, e.g. --pca {})",
            model.factors.len(),
            max.saturating_sub(model.factors.iter().filter(|f| f.kind == facefactor::model::FactorKind::Jaw).count())
        );
    }
    Ok(())
}

/// Builds the GPU scene for a model on a rig, drawn with `samples` per pixel (1 or 4).
pub fn scene(gpu: &Gpu, model: &FactorModel, mut rig: Rig, samples: u32, contact: ContactArgs) -> Result<Scene> {
    check_renderable(gpu, model, rig.mesh.positions.len())?;
    let basis = driven(&mut rig, model, contact)?;
    let units = rig.binding.units.symbol();
    eprintln!(
        "model → mesh: scale {:.4} {units}/mm, marker RMS residual {:.2} {units}",
        basis.registration.scale, basis.registration.rms_residual
    );
    Ok(Scene::new(gpu, rig, basis, samples))
}

pub fn write_png(path: &Path, image: &image::RgbaImage) -> Result<()> {
    write_atomically(path, |w| {
        let encoder = image::codecs::png::PngEncoder::new(w);
        image.write_with_encoder(encoder).map_err(std::io::Error::other)
    })
    .with_context(|| format!("writing {}", path.display()))
}

pub fn render(args: &RenderArgs) -> Result<()> {
    let model = args.face.load_model()?;
    let (values, channels) = parse_factor_values(&args.set, &model)?;
    let overlay = args.frame.overlay.as_deref().map(|o| parse_overlay(o, &model)).transpose()?;
    let rig = args.face.rig()?;
    let gpu = Gpu::new()?;
    eprintln!("GPU: {}", gpu.describe());
    let (msaa, fxaa) = antialiasing(args.look.msaa, args.frame.fxaa, || Ok(gpu.is_cpu()))?;
    let mut scene = scene(&gpu, &model, rig, msaa, args.face.contact)?;
    scene.renderer.set_fxaa(&gpu, fxaa);
    scene.renderer.set_key_shadow(&gpu, args.look.shadows);
    scene.gaze = args.look.gaze;
    scene.shot = args.frame.shot;
    scene.channels = channels;
    let image = scene.render(
        &gpu,
        &values,
        args.frame.view,
        Canvas { size: args.size, background: args.look.background.color },
        overlay.as_ref(),
    )?;
    write_png(&args.output, &image)?;
    eprintln!("{}×{} written to {}", args.size.0, args.size.1, args.output.display());
    Ok(())
}

/// The demo's stills: the default face at ±2σ of each factor, front and three-quarter.
pub fn factor_stills(model_path: &Path, dir: &Path) -> Result<()> {
    let model = FactorModel::load(model_path)?;
    let rig = load_or_default_rig(None, None, &PriorArgs::default())?;
    let gpu = Gpu::new()?;
    let (msaa, fxaa) = antialiasing(None, false, || Ok(gpu.is_cpu()))?;
    let mut scene = scene(&gpu, &model, rig, msaa, ContactArgs::default())?;
    scene.renderer.set_fxaa(&gpu, fxaa);
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let background = super::inputs::parse_background(super::inputs::DEFAULT_BACKGROUND).expect("a valid colour").color;
    let mut written = 0;
    for (k, factor) in model.factors.iter().enumerate() {
        for sign in [-2.0f32, 2.0] {
            let mut values = vec![0.0; model.factors.len()];
            values[k] = sign;
            for view in [View::Front, View::ThreeQuarter] {
                let image = scene.render(&gpu, &values, view, Canvas { size: (640, 480), background }, None)?;
                let view_name = if view == View::Front { "front" } else { "three-quarter" };
                let name = format!("{}_{}2sd_{view_name}.png", factor.name, if sign < 0.0 { "minus" } else { "plus" });
                write_png(&dir.join(name), &image)?;
                written += 1;
            }
        }
    }
    eprintln!("{written} stills (each factor at ±2σ) on {} written to {}", gpu.describe(), dir.display());
    Ok(())
}
