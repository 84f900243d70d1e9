//! The face commands: rig evaluation and rendering.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;

use facefactor::rig::{self, Binding, Rig, eval};

use super::RigEvalArgs;

/// Reads a mesh and a binding and computes the rig's weights.
fn load_rig(mesh: &Path, binding: &Path) -> Result<Rig> {
    let mesh = rig::read_mesh(mesh)?;
    let bound = Binding::read(binding)?;
    let start = Instant::now();
    let rig = Rig::new(mesh, &bound, binding)?;
    eprintln!(
        "rig: {} vertices, {} markers, weights in {:.2} s",
        rig.mesh.vertex_count(),
        rig.binding.names.len(),
        start.elapsed().as_secs_f64()
    );
    Ok(rig)
}

fn shape_name(path: &Path) -> String {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    name.trim_end_matches(".gz").trim_end_matches(".obj").to_string()
}

pub fn rig_eval(args: &RigEvalArgs) -> Result<()> {
    let rig = load_rig(&args.mesh, &args.binding)?;
    let mut shapes = Vec::new();
    for path in &args.shape {
        let positions = rig::read_obj_positions(path)?;
        if positions.len() != rig.mesh.vertex_count() {
            anyhow::bail!(
                "{}: {} vertices, the mesh has {} (a shape must have the mesh's topology)",
                path.display(),
                positions.len(),
                rig.mesh.vertex_count()
            );
        }
        shapes.push(eval::evaluate(&rig, &shape_name(path), &positions, args.method));
    }
    if args.json {
        let out = serde_json::json!({ "method": args.method, "shapes": shapes });
        println!("{out}");
    } else {
        let units = rig.binding.units.symbol();
        println!("{:<20} {:>12} {:>14}", "shape", "relative RMS", format!("max error {units}"));
        for s in &shapes {
            println!("{:<20} {:>12.3} {:>14.3}", s.name, s.relative_rms, s.max_error);
        }
    }
    Ok(())
}
