//! Ambient occlusion baked once per vertex: how much of the sky a vertex sees, from depth maps of
//! the mesh rendered (on the CPU) from directions spread evenly over the sphere. The mouth interior,
//! the nostrils, the eye sockets and the space behind the lips see little of it and go dark.

use rayon::prelude::*;

use glam::Vec3;

/// Directions the sky is sampled in, and each depth map's size in pixels.
const DIRECTIONS: usize = 96;
const MAP: usize = 384;

/// Per pose (the mesh's vertex positions in each of `poses`) and per vertex, the cosine-weighted
/// share of the hemisphere the vertex sees (1 = open sky, 0 = enclosed). Only `occluders` cast
/// shadows. A vertex is judged on the better of its two sides, so shells drawn from both sides and
/// meshes with mixed winding bake the side that faces out.
pub fn bake(poses: &[Vec<[f32; 3]>], triangles: &[[u32; 3]], occluders: &[bool]) -> Vec<Vec<f32>> {
    poses.iter().map(|positions| bake_pose(positions, triangles, occluders)).collect()
}

/// Evenly spread unit vectors (a Fibonacci lattice).
fn directions(count: usize) -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..count)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / count as f32;
            let r = (1.0 - y * y).sqrt();
            let a = golden * i as f32;
            Vec3::new(r * a.cos(), y, r * a.sin())
        })
        .collect()
}

fn bake_pose(positions: &[[f32; 3]], triangles: &[[u32; 3]], occluders: &[bool]) -> Vec<f32> {
    let p: Vec<Vec3> = positions.iter().map(|q| Vec3::from(*q)).collect();
    let normals = crate::rig::vertex_normals(positions, triangles);
    let (lo, hi) = p.iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), q| (lo.min(*q), hi.max(*q)));
    let centre = (lo + hi) / 2.0;
    let radius = ((hi - lo).length() / 2.0).max(f32::MIN_POSITIVE);
    let pixel = 2.0 * radius / MAP as f32;
    let casting: Vec<[u32; 3]> = triangles.iter().zip(occluders).filter(|(_, o)| **o).map(|(t, _)| *t).collect();
    let dirs = directions(DIRECTIONS);
    // For each direction, which vertices see the sky that way (one bit per vertex).
    let seen: Vec<Vec<bool>> = dirs
        .par_iter()
        .map(|&d| {
            let u = d.any_orthonormal_vector();
            let w = d.cross(u);
            let to_map = |q: Vec3| {
                let r = q - centre;
                let x = (r.dot(u) / radius * 0.5 + 0.5) * MAP as f32;
                let y = (r.dot(w) / radius * 0.5 + 0.5) * MAP as f32;
                (x, y, r.dot(d))
            };
            let projected: Vec<(f32, f32, f32)> = p.iter().map(|&q| to_map(q)).collect();
            let mut depth = vec![f32::NEG_INFINITY; MAP * MAP];
            for t in &casting {
                raster(&mut depth, t.map(|v| projected[v as usize]));
            }
            projected
                .iter()
                .zip(&normals)
                .map(|(&(x, y, z), n)| {
                    let c = n.dot(d).abs().max(0.2);
                    let bias = pixel * (1.5 + 1.5 * (1.0 - c * c).sqrt() / c);
                    let (i, j) = (x.floor() as isize, y.floor() as isize);
                    let inside = (0..MAP as isize).contains(&i) && (0..MAP as isize).contains(&j);
                    !inside || z + bias >= depth[j as usize * MAP + i as usize]
                })
                .collect()
        })
        .collect();
    (0..p.len())
        .map(|v| {
            let n = normals[v];
            let side = |s: f32| {
                let (mut open, mut all) = (0.0, 0.0);
                for (k, d) in dirs.iter().enumerate() {
                    let c = s * n.dot(*d);
                    if c > 0.0 {
                        all += c;
                        if seen[k][v] {
                            open += c;
                        }
                    }
                }
                if all > 0.0 { open / all } else { 1.0 }
            };
            side(1.0).max(side(-1.0))
        })
        .collect()
}

/// Keeps the nearest-to-the-sky depth (the largest) of a triangle over the pixels it covers; a
/// triangle smaller than a pixel still marks the pixels of its corners.
fn raster(depth: &mut [f32], t: [(f32, f32, f32); 3]) {
    let m = MAP as f32;
    let mut mark = |i: usize, j: usize, z: f32| {
        let cell = &mut depth[j * MAP + i];
        *cell = cell.max(z);
    };
    for &(x, y, z) in &t {
        if x >= 0.0 && y >= 0.0 && x < m && y < m {
            mark(x as usize, y as usize, z);
        }
    }
    let [(x0, y0, z0), (x1, y1, z1), (x2, y2, z2)] = t;
    let area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
    if area.abs() < 1e-12 {
        return;
    }
    let (xa, xb) = (x0.min(x1).min(x2).max(0.0), x0.max(x1).max(x2).min(m - 1.0));
    let (ya, yb) = (y0.min(y1).min(y2).max(0.0), y0.max(y1).max(y2).min(m - 1.0));
    if xa > xb || ya > yb {
        return;
    }
    for j in ya.floor() as usize..=yb.floor() as usize {
        let py = j as f32 + 0.5;
        for i in xa.floor() as usize..=xb.floor() as usize {
            let px = i as f32 + 0.5;
            let b0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) / area;
            let b1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) / area;
            let b2 = 1.0 - b0 - b1;
            if b0 >= 0.0 && b1 >= 0.0 && b2 >= 0.0 {
                mark(i, j, b0 * z0 + b1 * z1 + b2 * z2);
            }
        }
    }
}
