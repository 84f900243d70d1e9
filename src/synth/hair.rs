//! The default head's cropped hair: the scalp's skin above a hairline stands out by the hair's
//! depth, and the skin's texture paints strands there. The texture is a cylindrical map round the
//! head's axis (azimuth across, height down), so the strands run down the meridians from the
//! crown, as cropped hair lies; it is white below the hairline, where the skin keeps its colour,
//! and the hairline is soft and uneven over a few millimetres, as a real one thins out.

use std::f64::consts::PI;

use super::head::{self, smoothstep};

/// The hairline's height (mm) by azimuth about the head's axis (0 = front, radians): the
/// forehead's (the trichion some 60 mm above the nasion, Farkas' forehead height), the temples
/// receding, a sideburn before the ear, round over the ear, down behind it to the nape.
const HAIRLINE: [(f64, f64); 14] = [
    (0.0, 106.0),
    (0.35, 104.0),
    (0.62, 98.0),
    (0.85, 91.0),
    (1.05, 78.0),
    (1.22, 60.0),
    (1.32, 26.0),
    (1.42, 24.0),
    (1.50, 52.0),
    (1.88, 56.0),
    (2.02, 14.0),
    (2.35, -16.0),
    (2.8, -30.0),
    (PI, -34.0),
];
/// The hair's depth over the scalp (mm): on the crown and at the nape.
const DEPTH: [f64; 2] = [4.5, 2.0];
/// The texture's rows span these heights (mm), the top row above the crown; below the bottom
/// row's hairline margin it is white. Vertices keep within `MARGIN` rows of each end, so that a
/// filtered or mipmapped lookup does not wrap to the other end.
const TOP: f64 = 160.0;
const BOTTOM: f64 = -80.0;
const MARGIN: f64 = 20.0;
const SIZE: [u32; 2] = [1024, 512];
/// The hair's albedo (linear RGB, dark brown) and the skin's it multiplies.
const HAIR: [f64; 3] = [0.040, 0.027, 0.018];

/// The hairline's height at azimuth `u`.
pub fn hairline(u: f64) -> f64 {
    let a = u.abs().min(PI);
    let k = HAIRLINE.windows(2).position(|w| a <= w[1].0).unwrap_or(HAIRLINE.len() - 2);
    let ((u0, y0), (u1, y1)) = (HAIRLINE[k], HAIRLINE[k + 1]);
    y0 + (y1 - y0) * smoothstep(u0, u1, a)
}

/// How far the hair stands out of the scalp at azimuth `u` and height `y` (mm): its depth,
/// growing in over the first 10 mm above the hairline.
pub fn depth(u: f64, y: f64) -> f64 {
    let h = hairline(u);
    (DEPTH[1] + (DEPTH[0] - DEPTH[1]) * smoothstep(0.0, 110.0, y)) * smoothstep(h, h + 10.0, y)
}

/// A point of the scalp moved out by the hair's depth, away from the skull's centre (so the
/// crown rises as the sides widen).
pub fn over_scalp(p: [f64; 3], u: f64, y: f64) -> [f64; 3] {
    let t = depth(u, y);
    if t == 0.0 {
        return p;
    }
    let c = head::skull_centre();
    let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
    [0, 1, 2].map(|a| p[a] + t * d[a] / n)
}

/// The texture coordinate of the skin at azimuth `u` (−π … π) and height `y`.
pub fn uv(u: f64, y: f64) -> [f32; 2] {
    let margin = MARGIN / SIZE[1] as f64;
    let v = ((TOP - y) / (TOP - BOTTOM)).clamp(margin, 1.0 - margin);
    [((u + PI) / (2.0 * PI)) as f32, v as f32]
}

/// An integer hash to [0, 1) (SplitMix64's finaliser).
fn hash(mut x: u64) -> f64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    (x ^ (x >> 31)) as f64 / u64::MAX as f64
}

/// Smooth 1-D value noise over the strands (period `SIZE[0]`, so the map wraps round the head).
fn clumps(i: u32, scale: u32) -> f64 {
    let cells = SIZE[0] / scale;
    let (cell, f) = (i / scale, (i % scale) as f64 / scale as f64);
    let at = |c: u32| hash(u64::from(c % cells) + 7_777);
    at(cell) + (at(cell + 1) - at(cell)) * smoothstep(0.0, 1.0, f)
}

/// The skin's texture (sRGB RGBA): white where there is no hair; over the scalp the hair's colour
/// over the skin's albedo `skin` (which the renderer multiplies by it), strand by strand.
pub fn texture(skin: [f32; 3]) -> image::RgbaImage {
    let [w, h] = SIZE;
    image::RgbaImage::from_fn(w, h, |i, j| {
        let u = -PI + 2.0 * PI * (i as f64 + 0.5) / w as f64;
        let y = TOP - (TOP - BOTTOM) * (j as f64 + 0.5) / h as f64;
        // A strand per texel column, broken into lengths of differing shade; strands thin out
        // unevenly over the hairline's few millimetres.
        let strand = u64::from(i);
        let length = ((j as f64 + 40.0 * hash(strand << 20)) / 18.0).floor() as u64;
        let shade = (0.45 + 1.1 * hash(strand << 32 | length)) * (0.8 + 0.4 * clumps(i, 12));
        let uneven = 3.0 * (hash(strand << 40) - 0.5) + 2.0 * (clumps(i, 5) - 0.5);
        let cover = smoothstep(-2.0, 2.5, y - hairline(u) + uneven);
        let texel = |c: usize| {
            let hair = (HAIR[c] * shade / skin[c] as f64).min(1.0);
            let linear = 1.0 - cover + cover * hair;
            (crate::gpu::linear_to_srgb(linear as f32) * 255.0).round() as u8
        };
        image::Rgba([texel(0), texel(1), texel(2), 255])
    })
}
