//! Skinning weights over the surface: biharmonic interpolation from the marker vertices.
//!
//! Each marker's weight field minimises the discrete biharmonic energy xᵀ L M⁻¹ L x (cotangent
//! Laplacian L, lumped mass M) with x = 1 at its own vertex, 0 at the other markers and at the still
//! vertices. Distances are thereby measured over the surface: the fields flow along the mesh, never
//! across the mouth opening, and fall off smoothly toward the still parts. The fields are linear in
//! the marker values, so one sparse Cholesky factorisation serves every marker and every factor.
//! Parts with no marker and nothing still (the lower teeth, the tongue) take the weights of the
//! nearest solved vertex, so they follow the skin around them.

use std::collections::HashMap;

use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side, prelude::Solve};

use super::{RigError, binding::ResolvedBinding};

/// Per-vertex weights of each marker, vertex-major: `w[v * markers + m]`.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinWeights {
    /// How many markers.
    pub markers: usize,
    /// The weights.
    pub w: Vec<f32>,
}

impl SkinWeights {
    /// Vertex `v`'s weight of each marker.
    pub fn vertex(&self, v: usize) -> &[f32] {
        &self.w[v * self.markers..(v + 1) * self.markers]
    }

    /// The interpolated field of per-marker vectors `values[m]` at every vertex.
    pub fn interpolate(&self, values: &[[f64; 3]]) -> Vec<[f64; 3]> {
        assert_eq!(values.len(), self.markers);
        self.w
            .chunks_exact(self.markers.max(1))
            .map(|row| {
                let mut out = [0.0; 3];
                for (w, d) in row.iter().zip(values) {
                    for a in 0..3 {
                        out[a] += *w as f64 * d[a];
                    }
                }
                out
            })
            .collect()
    }
}

/// Vertices at the same position are one surface point (glTF splits vertices at UV seams).
fn weld(positions: &[[f32; 3]]) -> (Vec<usize>, Vec<[f64; 3]>) {
    let mut index: HashMap<[u32; 3], usize> = HashMap::with_capacity(positions.len());
    let mut node_of = Vec::with_capacity(positions.len());
    let mut nodes = Vec::new();
    for p in positions {
        let key = p.map(|c| if c == 0.0 { 0 } else { c.to_bits() });
        let n = *index.entry(key).or_insert_with(|| {
            nodes.push(p.map(|c| c as f64));
            nodes.len() - 1
        });
        node_of.push(n);
    }
    (node_of, nodes)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// The cotangent Laplacian as symmetric rows (neighbour, weight) with the diagonal first, and the
/// lumped (barycentric) mass of each node.
fn cotangent_laplacian(nodes: &[[f64; 3]], triangles: &[[usize; 3]]) -> (Vec<Vec<(usize, f64)>>, Vec<f64>) {
    let n = nodes.len();
    let mut rows: Vec<Vec<(usize, f64)>> = (0..n).map(|i| vec![(i, 0.0)]).collect();
    let mut mass = vec![0.0; n];
    let add = |rows: &mut Vec<Vec<(usize, f64)>>, i: usize, j: usize, w: f64| {
        for (a, b) in [(i, j), (j, i)] {
            match rows[a].iter_mut().skip(1).find(|e| e.0 == b) {
                Some(e) => e.1 += w,
                None => rows[a].push((b, w)),
            }
            rows[a][0].1 -= w;
        }
    };
    for t in triangles {
        let p = t.map(|i| nodes[i]);
        let area2 = {
            let c = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            dot(c, c).sqrt()
        };
        if area2 <= 1e-30 {
            continue;
        }
        for c in 0..3 {
            let (i, j, k) = (t[(c + 1) % 3], t[(c + 2) % 3], t[c]);
            let (e1, e2) = (sub(nodes[i], nodes[k]), sub(nodes[j], nodes[k]));
            add(&mut rows, i, j, 0.5 * dot(e1, e2) / area2);
            mass[t[c]] += area2 / 6.0;
        }
    }
    (rows, mass)
}

/// Connected components of the nodes over the triangles' edges.
fn components(n: usize, triangles: &[[usize; 3]]) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for t in triangles {
        for c in 0..2 {
            let (a, b) = (find(&mut parent, t[c]), find(&mut parent, t[c + 1]));
            if a != b {
                parent[a] = b;
            }
        }
    }
    (0..n).map(|i| find(&mut parent, i)).collect()
}

/// Computes the weights of every marker of `binding` at every vertex of the mesh.
pub fn skin_weights(
    positions: &[[f32; 3]],
    triangles: &[[u32; 3]],
    binding: &ResolvedBinding,
) -> Result<SkinWeights, RigError> {
    let (node_of, nodes) = weld(positions);
    let n = nodes.len();
    let markers = binding.vertices.len();
    let tris: Vec<[usize; 3]> = triangles
        .iter()
        .map(|t| t.map(|v| node_of[v as usize]))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        // A triangle of no area adds nothing to the Laplacian, so it must not join parts either:
        // a vertex only it holds would be a free vertex with no equation.
        .filter(|t| {
            let p = t.map(|i| nodes[i]);
            let c = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            dot(c, c).sqrt() > 1e-30
        })
        .collect();
    let (lap, mass) = cotangent_laplacian(&nodes, &tris);
    let comp = components(n, &tris);

    // What each node is: a marker's, still, or free.
    let mut marker_of = vec![usize::MAX; n];
    for (m, &v) in binding.vertices.iter().enumerate() {
        let node = node_of[v as usize];
        if marker_of[node] != usize::MAX {
            let other = &binding.names[marker_of[node]];
            return Err(RigError::Skin(format!(
                "markers {other} and {} are bound to the same vertex",
                binding.names[m]
            )));
        }
        marker_of[node] = m;
    }
    for &(v, m) in &binding.followers {
        let node = node_of[v as usize];
        if marker_of[node] == usize::MAX {
            marker_of[node] = m;
        }
    }
    let mut still = vec![false; n];
    for (v, &s) in binding.still.iter().enumerate() {
        still[node_of[v]] |= s;
    }
    // Indexed by a component's root node.
    let mut constrained = vec![false; n];
    for i in 0..n {
        constrained[comp[i]] |= marker_of[i] != usize::MAX || still[i];
    }
    let is_free = |i: usize| marker_of[i] == usize::MAX && !still[i] && constrained[comp[i]];
    let free_index: Vec<usize> = {
        let mut next = 0;
        (0..n)
            .map(|i| {
                if is_free(i) {
                    next += 1;
                    next - 1
                } else {
                    usize::MAX
                }
            })
            .collect()
    };
    let free = free_index.iter().filter(|&&f| f != usize::MAX).count();

    // Q = L M⁻¹ L, lower triangle, as triplets; merged after sorting.
    let mut entries: Vec<(usize, usize, f64)> = Vec::new();
    for k in 0..n {
        if mass[k] <= 0.0 {
            continue;
        }
        for &(i, a) in &lap[k] {
            for &(j, b) in &lap[k] {
                if i >= j {
                    entries.push((i, j, a * b / mass[k]));
                }
            }
        }
    }
    entries.sort_unstable_by_key(|e| (e.1, e.0));
    let mut triplets = Vec::new();
    let mut rhs = Mat::<f64>::zeros(free, markers);
    let mut e = 0;
    while e < entries.len() {
        let (i, j) = (entries[e].0, entries[e].1);
        let mut q = 0.0;
        while e < entries.len() && entries[e].0 == i && entries[e].1 == j {
            q += entries[e].2;
            e += 1;
        }
        match (free_index[i], free_index[j]) {
            (fi, fj) if fi != usize::MAX && fj != usize::MAX => triplets.push(Triplet::new(fi, fj, q)),
            (fi, _) if fi != usize::MAX && marker_of[j] != usize::MAX => rhs[(fi, marker_of[j])] -= q,
            (_, fj) if fj != usize::MAX && marker_of[i] != usize::MAX => rhs[(fj, marker_of[i])] -= q,
            _ => {}
        }
    }
    if free > 0 {
        let q = SparseColMat::<usize, f64>::try_new_from_triplets(free, free, &triplets)
            .map_err(|e| RigError::Skin(format!("sparse matrix: {e:?}")))?;
        let symbolic = SymbolicLlt::try_new(q.symbolic(), Side::Lower).map_err(|e| RigError::Skin(format!("{e:?}")))?;
        let llt = Llt::try_new_with_symbolic(symbolic, q.as_ref(), Side::Lower).map_err(|e| {
            RigError::Skin(format!("the biharmonic system is singular ({e:?}); is a part bound by one vertex only?"))
        })?;
        llt.solve_in_place(rhs.as_mut());
    }

    // Node weights: solved, fixed, or copied from the nearest solved node.
    let mut node_w = vec![0f32; n * markers];
    let mut solved = Vec::with_capacity(n);
    for i in 0..n {
        let row = &mut node_w[i * markers..(i + 1) * markers];
        if marker_of[i] != usize::MAX {
            row[marker_of[i]] = 1.0;
        } else if free_index[i] != usize::MAX {
            for (m, w) in row.iter_mut().enumerate() {
                *w = rhs[(free_index[i], m)] as f32;
            }
        }
        if constrained[comp[i]] {
            solved.push(i);
        }
    }
    for i in (0..n).filter(|&i| !constrained[comp[i]]) {
        let d2 = |j: &usize| dot(sub(nodes[i], nodes[*j]), sub(nodes[i], nodes[*j]));
        if let Some(&j) = solved.iter().min_by(|a, b| d2(a).total_cmp(&d2(b))) {
            node_w.copy_within(j * markers..(j + 1) * markers, i * markers);
        }
    }
    let mut w = Vec::with_capacity(positions.len() * markers);
    for &node in &node_of {
        w.extend_from_slice(&node_w[node * markers..(node + 1) * markers]);
    }
    Ok(SkinWeights { markers, w })
}
