//! Writes `assets/bindings/ict-facekit.json`: the synthetic speaker's 65-marker layout placed on
//! the ICT FaceKit head. The layout is registered (Umeyama) onto the mesh by seven landmarks
//! (nose tip, mouth corners, lip midpoints, chin), then each marker goes to the nearest face vertex
//! on its own side of the mouth slit, and the vertices of the lips' free edge follow the nearest
//! lip-contour marker on their side.
//!
//! `cargo run --example ict_binding -- ../shared/data/ict-facekit > assets/bindings/ict-facekit.json`

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use facefactor::rig::{self, Binding, BoundMarker, Still, Units};
use facefactor::synth;

/// ICT index ranges (upstream README, 0-based, inclusive).
const FACE: [u32; 2] = [0, 9408];
const HEAD_NECK: [u32; 2] = [9409, 11247];
const UPPER_TEETH: [u32; 2] = [17039, 19246];
const EYES: [u32; 2] = [21451, 26718];
const MOUTH_SOCKET: [u32; 2] = [11248, 13293];
const GUMS_TONGUE: [u32; 2] = [14062, 17038];
const LOWER_TEETH: [u32; 2] = [19247, 21450];
/// Below this height (cm, just above the mouth slit) the tongue, the lower gums and the floor of
/// the mouth ride on the jaw; above it the upper gums are skull-fixed.
const JAW_Y: f32 = -3.1;
/// The layout's markers on the jaw bone (the chin).
const JAW_MARKERS: [&str; 5] = ["E5", "E6", "E7", "E8", "E9"];
/// Multi-PIE landmarks: nose tip, mouth corners, upper and lower lip midpoints, chin.
const NOSE_TIP: usize = 30;
const CORNERS: [usize; 2] = [48, 54];
const UPPER_LIP: usize = 51;
const LOWER_LIP: usize = 57;
const CHIN: usize = 8;
/// Above this height (cm) the face is skull-fixed: forehead and brows.
const FOREHEAD_Y: f32 = 5.0;

#[allow(dead_code)] // the test suite includes this file for `binding` alone
fn main() -> Result<()> {
    let dir = PathBuf::from(std::env::args().nth(1).context("usage: ict_binding ICT_FACEKIT_DIR")?);
    print!("{}", binding(&dir)?.to_json());
    Ok(())
}

/// The layout bound to the ICT head in `dir` (its `generic_neutral_mesh.obj` and
/// `vertex_indices.json`).
pub fn binding(dir: &Path) -> Result<Binding> {
    let mesh = rig::read_obj(&dir.join("generic_neutral_mesh.obj"))?;
    let indices: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("vertex_indices.json"))?)?;
    let landmark = |i: usize| -> Result<usize> {
        indices["idx_to_landmark_verts"][i].as_u64().map(|v| v as usize).context("landmark index")
    };
    let p = |v: usize| mesh.positions[v].map(|c| c as f64);
    let layout = synth::layout();
    let mesh_frame = |name: &str| {
        let s = layout.iter().find(|m| m.name == name).expect("layout marker");
        [-s.rest[0], s.rest[2], s.rest[1]]
    };
    let (left, right) = {
        let (a, b) = (landmark(CORNERS[0])?, landmark(CORNERS[1])?);
        if p(a)[0] > p(b)[0] { (a, b) } else { (b, a) }
    };
    let pairs = [
        ("B5", landmark(NOSE_TIP)?),
        ("L1", left),
        ("L7", right),
        ("L4", landmark(UPPER_LIP)?),
        ("L10", landmark(LOWER_LIP)?),
        ("E7", landmark(CHIN)?),
    ];
    let src: Vec<[f64; 3]> = pairs.iter().map(|(n, _)| mesh_frame(n)).collect();
    let dst: Vec<[f64; 3]> = pairs.iter().map(|(_, v)| p(*v)).collect();
    let sim = rig::umeyama(&src, &dst).context("registering the layout")?;
    eprintln!("layout → ICT: scale {:.4} cm/mm, landmark RMS residual {:.2} cm", sim.scale, sim.rms_residual);

    // The slit's height at x: the lip line through the corners and the midline.
    let mid = 0.5 * (p(landmark(62)?)[1] + p(landmark(66)?)[1]);
    let corner = 0.5 * (p(left)[1] + p(right)[1]);
    let half = 0.5 * (p(left)[0] - p(right)[0]);
    let above_slit = |q: [f64; 3]| q[1] - (mid + (corner - mid) * (q[0] / half).powi(2).min(1.0));
    // The lips' free edge: boundary edges of the face polygons around the mouth.
    let mut edges = std::collections::HashMap::new();
    for t in mesh.triangles.iter().filter(|t| t.iter().all(|&v| v <= FACE[1])) {
        for c in 0..3 {
            let (a, b) = (t[c].min(t[(c + 1) % 3]), t[c].max(t[(c + 1) % 3]));
            *edges.entry((a, b)).or_insert(0) += 1;
        }
    }
    let (lo, hi) = (p(right), p(left));
    let mut slit: Vec<u32> = edges.iter().filter(|e| *e.1 == 1).flat_map(|e| [e.0.0, e.0.1]).collect();
    slit.sort_unstable();
    slit.dedup();
    slit.retain(|&v| {
        let q = p(v as usize);
        q[0] >= lo[0] - 0.2 && q[0] <= hi[0] + 0.2 && above_slit(q).abs() < 0.6 && q[2] > lo[2] - 0.5
    });
    eprintln!("mouth slit: {} vertices", slit.len());
    const UPPER: [&str; 5] = ["L2", "L3", "L4", "L5", "L6"];
    const LOWER: [&str; 5] = ["L8", "L9", "L10", "L11", "L12"];
    let mut markers: Vec<BoundMarker> = Vec::new();
    for spec in &layout {
        // The nearest face vertex on the marker's own side of the slit.
        let target = sim.apply(mesh_frame(&spec.name));
        let name = spec.name.as_str();
        let upper = name.starts_with('C') || UPPER.contains(&name);
        let lower = name.starts_with('D') || LOWER.contains(&name);
        let d2 = |v: u32| (0..3).map(|a| (p(v as usize)[a] - target[a]).powi(2)).sum::<f64>();
        let best = (FACE[0]..=FACE[1])
            .filter(|&v| {
                let side = above_slit(p(v as usize));
                !((upper && side < 0.0) || (lower && side > 0.0))
            })
            .min_by(|&a, &b| d2(a).total_cmp(&d2(b)))
            .context("no vertex on the marker's side of the slit")?;
        markers.push(BoundMarker { name: spec.name.clone(), vertex: Some(best), point: None, follow: Vec::new() });
    }
    // Beyond the lip-contour markers the surface ends at the free edge, where interpolation would
    // extrapolate: each edge vertex follows the contour marker (or corner) on its side nearest in x.
    for &v in &slit {
        let q = p(v as usize);
        let side_names: &[&str] = if above_slit(q) >= 0.0 { &UPPER } else { &LOWER };
        let dx = |m: &BoundMarker| (p(m.vertex.expect("bound by vertex") as usize)[0] - q[0]).abs();
        let best = (0..markers.len())
            .filter(|&i| {
                matches!(markers[i].name.as_str(), "L1" | "L7") || side_names.contains(&markers[i].name.as_str())
            })
            .min_by(|&a, &b| dx(&markers[a]).total_cmp(&dx(&markers[b])))
            .expect("the layout has lip-contour markers");
        if markers[best].vertex != Some(v) {
            markers[best].follow.push(v);
        }
    }
    let rigid: Vec<u32> = indices["idx_to_rigid_verts"]
        .as_array()
        .context("idx_to_rigid_verts")?
        .iter()
        .filter_map(|v| v.as_u64().map(|v| v as u32))
        .filter(|v| (HEAD_NECK[0]..=HEAD_NECK[1]).contains(v))
        .collect();
    let forehead = (FACE[0]..=FACE[1]).filter(|&v| mesh.positions[v as usize][1] > FOREHEAD_Y);
    let range = |[a, b]: [u32; 2]| a..=b;
    let below_jaw_line = |v: &u32| mesh.positions[*v as usize][1] < JAW_Y;
    let upper_gums = range(GUMS_TONGUE).filter(|v| !below_jaw_line(v));
    let mut still = vec![Still::Range(UPPER_TEETH), Still::Range(EYES)];
    still.extend(Still::runs(rigid.into_iter().chain(forehead).chain(upper_gums)));
    let carried = range(LOWER_TEETH).chain(range(GUMS_TONGUE).chain(range(MOUTH_SOCKET)).filter(below_jaw_line));
    let jaw = rig::JawBinding {
        markers: JAW_MARKERS.iter().map(|m| m.to_string()).collect(),
        vertices: Still::runs(carried),
    };
    Ok(Binding {
        description: "ICT FaceKit generic_neutral_mesh.obj (MIT, USC ICT; not included): the synthetic speaker's \
                      65-marker layout at ICT vertices. Still: forehead, back of the head, upper teeth and gums, eyes. The jaw carries the lower teeth, the tongue and the floor of the mouth. \
                      Written by `cargo run --example ict_binding`."
            .into(),
        mesh_units: Units::Cm,
        markers,
        still,
        face: Some(FACE),
        jaw: Some(jaw),
        lip_contour: None,
    })
}
