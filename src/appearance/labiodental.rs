//! The labiodental contact: at /f v/ the lower lip rises to the upper incisors' edges. Listeners
//! read /f v/ from that contact, and no factor model makes it: the lower lip's tuck under the
//! upper teeth is its own gesture, which a chin-guided jaw and two lip components do not span.
//! So it is a channel (`labiodental`, 0 … 1), drawn on top of the factors as a blink is.
//!
//! Found from the mesh: the mouth slit is the skin's boundary loop nearest the upper front teeth
//! (of the skin's parts, together or alone, the flattest such loop at least 15 mm wide);
//! its lower side (the edges whose triangles lie below them) is the lower lip's inner edge; the
//! upper incisors' edge is, per millimetre across, the lowest vertex of the upper front teeth. At
//! weight w each lower-lip vertex v moves by w·s(v)·(g_a − d_a(f)): a is the lip's edge vertex
//! nearest v over the skin, g_a takes a from its rest onto the teeth's edge, and d_a(f) is where
//! the factors have moved a. So at w = 1 the edge meets the teeth whatever the jaw and lips do,
//! and the lip below it follows less and less (s: 1 at the edge, 0 some 12 mm down the skin and
//! toward the mouth's corners). The upper lip lifts as far as it must to show 1.5 mm of the
//! incisors (the factors of a speaker who closes the lips for /f/ would press it onto them).

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use glam::Vec3;

use super::{Look, Tissue, smoothstep};
use crate::gpu::Tuck;
use crate::rig::{Mesh, ResolvedBinding};

/// How far down the skin from its edge the lower lip follows the contact (mm).
const REACH_MM: f32 = 12.0;
/// Over the first share of [`REACH_MM`] the lip follows whole.
const WHOLE: f32 = 0.2;
/// Across the slit (as a share of its half-width), where the lip begins and ends to follow: the
/// corners stay.
const ACROSS: [f32; 2] = [0.35, 0.95];
/// Where the lip's edge comes to rest against the teeth: this far in front of and below their
/// edge (mm), so that it touches without passing into them.
const CLEARANCE_MM: f32 = 0.3;
/// How much of the upper incisors the upper lip shows at the contact, at least (mm): it lifts
/// clear of them, as in /f v/, where the factors press it down.
const SHOW_MM: f32 = 1.5;
/// The widest notch between two crowns' edges that the teeth's edge spans (mm).
const GAP_MM: f32 = 2.0;
/// The front teeth: those within this depth of the foremost upper tooth (mm).
const FRONT_DEPTH_MM: f32 = 6.0;

/// A mesh's labiodental contact, ready for the deformation pass.
#[derive(Clone, Debug)]
pub struct Labiodental {
    /// Per vertex: its share of the contact and its edge vertex ([`Tuck`]).
    pub tucks: Vec<Tuck>,
    /// The lower lip's edge toward the mouth: per millimetre across, its highest vertex.
    pub lip_edge: Vec<u32>,
    /// The upper incisors' edge, one point per millimetre across (mesh coordinates).
    pub teeth_edge: Vec<Vec3>,
}

/// The contact of `mesh`, or `None` where it has no upper teeth (the binding's jaw tells upper from
/// lower) or no mouth slit in front of them.
pub fn labiodental(mesh: &Mesh, look: &Look, binding: &ResolvedBinding) -> Option<Labiodental> {
    let mm = binding.units.per_mm();
    let tissue = look.vertex_tissues(mesh);
    let carried = {
        let mut carried = vec![false; mesh.vertex_count()];
        for &v in &binding.jaw.as_ref()?.carried {
            carried[v as usize] = true;
        }
        carried
    };
    let at = |v: u32| Vec3::from(mesh.positions[v as usize]);
    let upper: Vec<u32> = (0..mesh.vertex_count() as u32)
        .filter(|&v| tissue[v as usize] == Tissue::Teeth && !carried[v as usize])
        .collect();
    let foremost = upper.iter().map(|&v| at(v).z).fold(f32::MIN, f32::max);
    let front: Vec<u32> = upper.iter().copied().filter(|&v| at(v).z >= foremost - FRONT_DEPTH_MM * mm).collect();
    if front.is_empty() {
        return None;
    }
    let teeth_centre = front.iter().map(|&v| at(v)).sum::<Vec3>() / front.len() as f32;

    // The skin's parts, alone and together: a mouth's socket drawn as skin (ICT's) closes the slit
    // in the whole, and a lip part has its outer border besides the slit.
    let parts: Vec<Vec<[u32; 3]>> = look
        .parts
        .iter()
        .filter(|p| matches!(look.tissues[p.material], Tissue::Skin | Tissue::Lips))
        .map(|p| mesh.triangles[p.first as usize..(p.first + p.count) as usize].to_vec())
        .collect();
    let whole: Vec<[u32; 3]> = parts.concat();
    let (skin, slit) = std::iter::once(&whole)
        .chain(&parts)
        .filter_map(|triangles| mouth_slit(triangles, &at, teeth_centre, mm).map(|slit| (triangles, slit)))
        .min_by(|a, b| height(&a.1, &at).total_cmp(&height(&b.1, &at)))?;
    let (lo, hi) = slit
        .iter()
        .flat_map(|&(a, b, _)| [at(a).x, at(b).x])
        .fold((f32::MAX, f32::MIN), |(lo, hi), x| (lo.min(x), hi.max(x)));
    let (middle, half_width) = ((lo + hi) / 2.0, (hi - lo) / 2.0);
    // The slit's two sides, corner to corner. The lower lip's is the lower over the middle, or
    // where they lie within a millimetre (lips sealed at rest), the one whose skin lies below it.
    let [a, b] = sides(&slit, &at)?;
    let n = mesh.vertex_count();
    let open = |v: u32| matches!(tissue[v as usize], Tissue::Skin | Tissue::Lips) && !binding.still[v as usize];
    let central = |side: &[u32]| -> Vec<u32> {
        side.iter().copied().filter(|&v| (at(v).x - middle).abs() < 0.3 * half_width).collect()
    };
    let mean_y = |vs: &[u32]| vs.iter().map(|&v| at(v).y).sum::<f32>() / vs.len().max(1) as f32;
    let below = |side: &[u32], other: &[u32]| -> f32 {
        let central = central(side);
        let (distance, _) = nearest_over_skin(n, skin, &at, &central, 5.0 * mm, |v| open(v) && !other.contains(&v));
        let around: Vec<u32> = (0..n as u32).filter(|&v| distance[v as usize].is_some_and(|d| d > 0.0)).collect();
        mean_y(&around) - mean_y(&central)
    };
    let lower_first = match mean_y(&central(&a)) - mean_y(&central(&b)) {
        d if d.abs() >= mm => d < 0.0,
        _ => below(&a, &b) < below(&b, &a),
    };
    let (lower, upper) = if lower_first { (a, b) } else { (b, a) };
    // The lower lip: what lies nearer its side of the slit than the upper's, over the skin.
    let both: Vec<u32> = lower.iter().chain(&upper).copied().collect();
    let (near, side_of) = nearest_over_skin(n, skin, &at, &both, REACH_MM * mm, open);
    let in_lower: Vec<bool> = (0..n).map(|v| near[v].is_some() && lower.contains(&side_of[v])).collect();
    let in_upper: Vec<bool> = (0..n).map(|v| near[v].is_some() && !in_lower[v]).collect();
    // Each lip's edge toward the mouth: per millimetre across, the lower lip's highest vertex and
    // the upper lip's lowest (the slit's side on a lip without an inner surface, the crest of one
    // that curls in).
    let crest = |region: &[bool], higher: bool| -> Vec<u32> {
        let mut crest: HashMap<i32, u32> = HashMap::new();
        for v in (0..n as u32).filter(|&v| region[v as usize] && (at(v).x - middle).abs() <= half_width) {
            let e = crest.entry(((at(v).x - middle) / mm).floor() as i32).or_insert(v);
            if (at(v).y > at(*e).y) == higher {
                *e = v;
            }
        }
        let mut crest: Vec<u32> = crest.into_values().collect();
        crest.sort_by(|&p, &q| at(p).x.total_cmp(&at(q).x));
        crest
    };
    let (lip_edge, upper_edge) = (crest(&in_lower, true), crest(&in_upper, false));
    let teeth_edge = lowest_per_millimetre(&front, &at, middle, half_width, mm);
    if lip_edge.len() < 3 || teeth_edge.is_empty() {
        return None;
    }
    let mut tucks = vec![Tuck::default(); n];
    for (edge, region, lift) in [(&lip_edge, &in_lower, 0), (&upper_edge, &in_upper, 1)] {
        let (reach, anchor) = nearest_over_skin(n, skin, &at, edge, REACH_MM * mm, |v| region[v as usize]);
        for (v, tuck) in tucks.iter_mut().enumerate() {
            let Some(d) = reach[v] else { continue };
            let across = (at(v as u32).x - middle).abs() / half_width;
            tuck.reach = (1.0 - smoothstep(WHOLE * REACH_MM * mm, REACH_MM * mm, d))
                * (1.0 - smoothstep(ACROSS[0], ACROSS[1], across));
            tuck.anchor = anchor[v];
            tuck.lift = lift;
        }
    }
    // Past the teeth's edge at either end (the arch turns back there), the lip moves as it does at
    // that end: a goal held at the end's point would fold the lip where the two meet.
    let (left, right) = (teeth_edge[0].x, teeth_edge[teeth_edge.len() - 1].x);
    let ends = |x: f32| x.clamp(left, right);
    let offset = |a: u32| -> Vec3 {
        let p = at(a);
        let (y, z) = interpolate(&teeth_edge, p.x);
        Vec3::new(p.x, y - CLEARANCE_MM * mm, z + CLEARANCE_MM * mm) - p
    };
    for &a in &lip_edge {
        let x = at(a).x;
        let end = lip_edge
            .iter()
            .copied()
            .filter(|&e| (left..=right).contains(&at(e).x))
            .min_by(|&p, &q| (at(p).x - ends(x)).abs().total_cmp(&(at(q).x - ends(x)).abs()));
        let goal = if (left..=right).contains(&x) { offset(a) } else { end.map_or(Vec3::ZERO, offset) };
        tucks[a as usize].goal = goal.to_array();
    }
    for &a in &upper_edge {
        let p = at(a);
        tucks[a as usize].goal = [0.0, interpolate(&teeth_edge, p.x).0 + SHOW_MM * mm - p.y, 0.0];
    }
    // The front teeth the lips part from are lit as with the mouth open (the occlusion follows
    // the factors' opening, which the contact does not change).
    if let Some(open) = look.pose_occlusion.get(1) {
        for &v in &front {
            tucks[v as usize] =
                Tuck { goal: [open[v as usize], 0.0, 0.0], reach: 1.0, anchor: v, lift: 2, ..Tuck::default() };
        }
    }
    Some(Labiodental { tucks, lip_edge, teeth_edge })
}

/// How far the mouth's slit is from the front teeth, at the most (mm), and how wide it is at the
/// least.
const SLIT_MM: [f32; 2] = [25.0, 15.0];

/// How tall a loop of boundary edges stands.
fn height(edges: &[(u32, u32, u32)], at: &impl Fn(u32) -> Vec3) -> f32 {
    let ys = edges.iter().flat_map(|&(a, b, _)| [at(a).y, at(b).y]);
    let (lo, hi) = ys.fold((f32::MAX, f32::MIN), |(lo, hi), y| (lo.min(y), hi.max(y)));
    hi - lo
}

/// The boundary edges `(a, b, the triangle's third vertex)` of the mouth's slit among `skin`'s
/// boundary loops: of those at least [`SLIT_MM`] wide, the one that comes nearest `near` (the
/// front teeth), within [`SLIT_MM`]. `mm`: mesh units per millimetre.
fn mouth_slit(skin: &[[u32; 3]], at: &impl Fn(u32) -> Vec3, near: Vec3, mm: f32) -> Option<Vec<(u32, u32, u32)>> {
    let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
    for t in skin {
        for i in 0..3 {
            let (a, b, c) = (t[i], t[(i + 1) % 3], t[(i + 2) % 3]);
            edges.entry((a.min(b), a.max(b))).or_insert((0, c)).0 += 1;
        }
    }
    let boundary: Vec<(u32, u32, u32)> =
        edges.into_iter().filter(|(_, (count, _))| *count == 1).map(|((a, b), (_, c))| (a, b, c)).collect();
    // The loops: vertices joined by boundary edges.
    let mut root: HashMap<u32, u32> = HashMap::new();
    fn find(root: &mut HashMap<u32, u32>, v: u32) -> u32 {
        let mut r = v;
        while let Some(&up) = root.get(&r).filter(|&&up| up != r) {
            r = up;
        }
        root.insert(v, r);
        r
    }
    for &(a, b, _) in &boundary {
        root.entry(a).or_insert(a);
        root.entry(b).or_insert(b);
        let (ra, rb) = (find(&mut root, a), find(&mut root, b));
        root.insert(ra, rb);
    }
    // Per loop: its nearest approach to `near` and its extent across.
    let mut loops: HashMap<u32, (f32, f32, f32)> = HashMap::new();
    for &(a, b, _) in &boundary {
        let r = find(&mut root, a);
        let e = loops.entry(r).or_insert((f32::MAX, f32::MAX, f32::MIN));
        for p in [at(a), at(b)] {
            *e = (e.0.min(p.distance(near)), e.1.min(p.x), e.2.max(p.x));
        }
    }
    let (&slit, _) = loops
        .iter()
        .filter(|(_, (d, lo, hi))| *d <= SLIT_MM[0] * mm && hi - lo >= SLIT_MM[1] * mm)
        .min_by(|a, b| a.1.0.total_cmp(&b.1.0))?;
    Some(boundary.into_iter().filter(|&(a, ..)| find(&mut root, a) == slit).collect())
}

/// The two sides of a loop of boundary edges, each from the loop's leftmost vertex to its
/// rightmost (both hold those two); `None` where the loop is not a simple one.
fn sides(edges: &[(u32, u32, u32)], at: &impl Fn(u32) -> Vec3) -> Option<[Vec<u32>; 2]> {
    let mut next: HashMap<u32, Vec<u32>> = HashMap::new();
    for &(a, b, _) in edges {
        next.entry(a).or_default().push(b);
        next.entry(b).or_default().push(a);
    }
    if next.values().any(|n| n.len() != 2) {
        return None;
    }
    let by_x = |a: &&u32, b: &&u32| at(**a).x.total_cmp(&at(**b).x);
    let (&start, &end) = (next.keys().min_by(by_x)?, next.keys().max_by(by_x)?);
    let walk = |first: u32| -> Vec<u32> {
        let (mut path, mut previous, mut v) = (vec![start], start, first);
        while v != end && path.len() <= next.len() {
            path.push(v);
            let step = if next[&v][0] == previous { next[&v][1] } else { next[&v][0] };
            (previous, v) = (v, step);
        }
        path.push(end);
        path
    };
    Some([walk(next[&start][0]), walk(next[&start][1])])
}

/// Per millimetre across (within `half_width` of `middle`), the lowest of `vertices` within
/// [`GAP_MM`] either side: the teeth's edge without the notches between crowns.
fn lowest_per_millimetre(
    vertices: &[u32],
    at: &impl Fn(u32) -> Vec3,
    middle: f32,
    half_width: f32,
    mm: f32,
) -> Vec<Vec3> {
    let mut lowest: HashMap<i32, Vec3> = HashMap::new();
    for &v in vertices {
        let p = at(v);
        if (p.x - middle).abs() > half_width {
            continue;
        }
        let bin = ((p.x - middle) / mm).floor() as i32;
        let e = lowest.entry(bin).or_insert(p);
        if p.y < e.y {
            *e = p;
        }
    }
    let mut bins: Vec<(i32, Vec3)> = lowest.into_iter().collect();
    bins.sort_by_key(|b| b.0);
    let reach = GAP_MM as i32;
    bins.iter()
        .map(|&(bin, p)| {
            let low =
                bins.iter().filter(|b| (b.0 - bin).abs() <= reach).map(|b| b.1).min_by(|a, b| a.y.total_cmp(&b.y));
            Vec3::new(p.x, low.unwrap_or(p).y, low.unwrap_or(p).z)
        })
        .collect()
}

/// The (y, z) of the polyline `points` (sorted by x) at `x`, held at its ends.
fn interpolate(points: &[Vec3], x: f32) -> (f32, f32) {
    let i = points.partition_point(|p| p.x < x);
    let p = match i {
        0 => points[0],
        i if i == points.len() => points[i - 1],
        i => {
            let (a, b) = (points[i - 1], points[i]);
            let t = if b.x > a.x { (x - a.x) / (b.x - a.x) } else { 0.0 };
            a.lerp(b, t)
        }
    };
    (p.y, p.z)
}

/// Per vertex, its distance over the edges of `triangles` to the nearest of `sources` (within
/// `limit`, through vertices `open` allows) and which source that is.
fn nearest_over_skin(
    count: usize,
    triangles: &[[u32; 3]],
    at: &impl Fn(u32) -> Vec3,
    sources: &[u32],
    limit: f32,
    open: impl Fn(u32) -> bool,
) -> (Vec<Option<f32>>, Vec<u32>) {
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); count];
    for t in triangles {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
        }
    }
    #[derive(PartialEq)]
    struct Step(f32, u32, u32);
    impl Eq for Step {}
    impl Ord for Step {
        fn cmp(&self, other: &Step) -> Ordering {
            other.0.total_cmp(&self.0)
        }
    }
    impl PartialOrd for Step {
        fn partial_cmp(&self, other: &Step) -> Option<Ordering> {
            Some(self.cmp(other))
        }
    }
    let mut distance: Vec<Option<f32>> = vec![None; count];
    let mut anchor = vec![0u32; count];
    let mut heap: BinaryHeap<Step> = sources.iter().map(|&s| Step(0.0, s, s)).collect();
    while let Some(Step(d, v, from)) = heap.pop() {
        if distance[v as usize].is_some() {
            continue;
        }
        distance[v as usize] = Some(d);
        anchor[v as usize] = from;
        for &n in &neighbours[v as usize] {
            let next = d + at(v).distance(at(n));
            if distance[n as usize].is_none() && next <= limit && open(n) {
                heap.push(Step(next, n, from));
            }
        }
    }
    (distance, anchor)
}
