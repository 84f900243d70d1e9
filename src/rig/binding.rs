//! Where each marker sits on a mesh, and which parts of the mesh never move.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Mesh, RigError, Units};

/// One marker's place on the mesh: a vertex, or a point that is snapped to its nearest vertex.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoundMarker {
    /// The marker's name in the recording.
    pub name: String,
    /// The vertex it sits on (0-based).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertex: Option<u32>,
    /// Or a point in mesh units, snapped to the nearest skin vertex.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<[f64; 3]>,
    /// Vertices that move exactly as this marker does (a lip's free edge beside its marker).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub follow: Vec<u32>,
}

/// A still vertex or an inclusive range of them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Still {
    /// One vertex.
    Vertex(u32),
    /// The vertices `first..=last`.
    Range([u32; 2]),
}

impl Still {
    /// Runs of consecutive vertices, as ranges.
    pub fn runs(vertices: impl IntoIterator<Item = u32>) -> Vec<Still> {
        let mut sorted: Vec<u32> = vertices.into_iter().collect();
        sorted.sort_unstable();
        sorted.dedup();
        let mut out = Vec::new();
        let mut i = 0;
        while i < sorted.len() {
            let mut j = i;
            while j + 1 < sorted.len() && sorted[j + 1] == sorted[j] + 1 {
                j += 1;
            }
            out.push(if i == j { Still::Vertex(sorted[i]) } else { Still::Range([sorted[i], sorted[j]]) });
            i = j + 1;
        }
        out
    }
}

/// Parts that move rigidly with the jaw bone (lower teeth, tongue, floor of the mouth), and the
/// markers on the bone whose motion says how.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JawBinding {
    /// Markers on the jaw bone (chin, lower incisors): at least two. The bone's rigid motion is
    /// fitted to those the model measures; those it does not measure move with the bone.
    pub markers: Vec<String>,
    /// The vertices carried by the jaw: single vertices or inclusive ranges.
    pub vertices: Vec<Still>,
}

/// A binding file (JSON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Binding {
    /// Free text: what mesh this is for and where it comes from.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// The mesh's units.
    pub mesh_units: Units,
    /// Where each marker of the model sits on the mesh.
    pub markers: Vec<BoundMarker>,
    /// Vertices held still (skull, back of head, eyes, upper teeth): single vertices or inclusive
    /// ranges `[first, last]`.
    #[serde(default)]
    pub still: Vec<Still>,
    /// The inclusive vertex range of the face proper: what cameras frame and `rig-eval` scores.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub face: Option<[u32; 2]>,
    /// What the jaw carries rigidly; without it those parts follow the nearest skin.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jaw: Option<JawBinding>,
    /// The vermilion border as vertices in order round the lips (a corner, the upper lip, the
    /// other corner, the lower lip), which a mesh without a lip material is painted inside.
    /// Without it, the bound markers L1–L12 of the synthetic speaker's layout, if present.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lip_contour: Option<Vec<u32>>,
}

impl Binding {
    /// Reads a binding file (JSON), naming the line and column of what does not parse.
    pub fn read(path: &Path) -> Result<Binding, RigError> {
        let text = crate::text::read(path).map_err(|e| RigError::Io { path: path.into(), error: e })?;
        crate::text::json_keys_unique(&text).and_then(|()| serde_json::from_str(&text)).map_err(|e| RigError::Binding {
            path: path.into(),
            message: format!("line {}, column {}: {e}", e.line(), e.column()),
        })
    }

    /// The binding as its file holds it (pretty JSON, a final newline).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("a binding serialises");
        s.push('\n');
        s
    }

    /// Resolves every marker to a vertex of `mesh` and checks the still ranges; errors name the
    /// marker or range at fault.
    pub fn resolve(&self, mesh: &Mesh, source: &Path) -> Result<ResolvedBinding, RigError> {
        let bad = |message: String| RigError::Binding { path: source.into(), message };
        if let Some(u) = mesh.units
            && u != self.mesh_units
        {
            return Err(bad(format!(
                "the binding says the mesh is in {}, the mesh file says {}",
                self.mesh_units.symbol(),
                u.symbol()
            )));
        }
        let n = mesh.vertex_count();
        let mut names: Vec<String> = Vec::with_capacity(self.markers.len());
        let mut vertices = Vec::with_capacity(self.markers.len());
        let mut followers = Vec::new();
        for m in &self.markers {
            if names.contains(&m.name) {
                return Err(bad(format!("marker {} is bound twice", m.name)));
            }
            let v = match (m.vertex, m.point) {
                (Some(v), None) if (v as usize) < n => v,
                (Some(v), None) => {
                    return Err(bad(format!("marker {}: vertex {v} is beyond the mesh's {n} vertices", m.name)));
                }
                (None, Some(p)) => nearest_vertex(mesh, p),
                _ => return Err(bad(format!("marker {}: give exactly one of `vertex` and `point`", m.name))),
            };
            if let Some(&f) = m.follow.iter().find(|&&f| f as usize >= n) {
                return Err(bad(format!("marker {}: follower vertex {f} is beyond the mesh's {n} vertices", m.name)));
            }
            followers.extend(m.follow.iter().map(|&f| (f, names.len())));
            names.push(m.name.clone());
            vertices.push(v);
        }
        let mark = |entries: &[Still], what: &str| -> Result<Vec<bool>, RigError> {
            let mut marked = vec![false; n];
            for entry in entries {
                let [a, b] = match *entry {
                    Still::Vertex(v) => [v, v],
                    Still::Range(r) => r,
                };
                if a > b || b as usize >= n {
                    return Err(bad(format!("{what} range [{a}, {b}] is not within the mesh's {n} vertices")));
                }
                marked[a as usize..=b as usize].fill(true);
            }
            Ok(marked)
        };
        let still = mark(&self.still, "still")?;
        let jaw = match &self.jaw {
            None => None,
            Some(jaw) => {
                let markers = jaw
                    .markers
                    .iter()
                    .map(|m| {
                        names.iter().position(|n| n == m).ok_or_else(|| bad(format!("jaw marker {m} is not bound")))
                    })
                    .collect::<Result<Vec<usize>, RigError>>()?;
                if markers.len() < 2 {
                    return Err(bad("the jaw needs at least two markers".into()));
                }
                let carried = mark(&jaw.vertices, "jaw")?;
                Some(ResolvedJaw { markers, carried: (0..n as u32).filter(|&v| carried[v as usize]).collect() })
            }
        };
        let face = match self.face {
            Some([a, b]) if a <= b && (b as usize) < n => a as usize..b as usize + 1,
            Some([a, b]) => return Err(bad(format!("face range [{a}, {b}] is not within the mesh's {n} vertices"))),
            None => 0..n,
        };
        let lip_contour = match &self.lip_contour {
            Some(contour) if contour.len() < 4 => {
                return Err(bad(format!("lip_contour: {} vertices; a contour needs at least 4", contour.len())));
            }
            Some(contour) => match contour.iter().find(|&&v| v as usize >= n) {
                Some(v) => return Err(bad(format!("lip_contour: vertex {v} is beyond the mesh's {n} vertices"))),
                None => Some(contour.clone()),
            },
            None => LIP_CONTOUR
                .iter()
                .map(|m| names.iter().position(|n| n == m).map(|i| vertices[i]))
                .collect::<Option<Vec<u32>>>(),
        };
        Ok(ResolvedBinding { names, vertices, followers, still, face, units: self.mesh_units, jaw, lip_contour })
    }
}

/// The lip contour of the synthetic speaker's layout: corner, upper lip, corner, lower lip.
pub const LIP_CONTOUR: [&str; 12] = ["L1", "L2", "L3", "L4", "L5", "L6", "L7", "L8", "L9", "L10", "L11", "L12"];

fn nearest_vertex(mesh: &Mesh, p: [f64; 3]) -> u32 {
    let d2 = |q: &[f32; 3]| (0..3).map(|a| (q[a] as f64 - p[a]).powi(2)).sum::<f64>();
    let best = mesh.positions.iter().enumerate().min_by(|a, b| d2(a.1).total_cmp(&d2(b.1)));
    best.map(|(i, _)| i as u32).unwrap_or(0)
}

/// A binding checked against its mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedBinding {
    /// The markers' names, in the binding's order.
    pub names: Vec<String>,
    /// The vertex of each marker.
    pub vertices: Vec<u32>,
    /// (vertex, marker index): vertices that move exactly with a marker.
    pub followers: Vec<(u32, usize)>,
    /// Per vertex: held still.
    pub still: Vec<bool>,
    /// The face region's vertices (the whole mesh unless the binding says).
    pub face: std::ops::Range<usize>,
    /// The mesh's units.
    pub units: Units,
    /// What the jaw carries rigidly, where the binding says.
    pub jaw: Option<ResolvedJaw>,
    /// The vermilion border's vertices in order (see [`Binding::lip_contour`]).
    pub lip_contour: Option<Vec<u32>>,
}

/// The jaw's markers (indices into the binding's) and the vertices it carries.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedJaw {
    /// The markers on the jaw bone whose motion the jaw's rigid motion is fitted to.
    pub markers: Vec<usize>,
    /// The vertices it carries (lower teeth, gums, tongue).
    pub carried: Vec<u32>,
}

impl ResolvedBinding {
    /// The index of marker `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}
