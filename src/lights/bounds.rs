//! Spatial and directional bounds of emitters, and the importance of a cluster of lights for a
//! shading point (Conty & Kulla 2018, in the form of pbrt-v4's `LightBounds::Importance`).
//! `glsl/lights/samplers.glsl` has the same function; keep them in step.

use glam::{BVec4A, Vec3, Vec4};

use crate::layout::{GpuLight, LIGHT_PARALLELOGRAM, LIGHT_POINT, LIGHT_SPOT, LIGHT_TRIANGLE, LIGHT_TWO_SIDED};

/// A cone of directions: axis `w` and cos of its half-angle (−1: all directions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionCone {
    pub w: Vec3,
    pub cos_theta: f32,
}

impl DirectionCone {
    pub fn all() -> Self {
        Self { w: Vec3::Z, cos_theta: -1.0 }
    }

    /// The smallest cone holding both (pbrt-v4's `Union(DirectionCone, DirectionCone)`).
    pub fn union(a: Self, b: Self) -> Self {
        let theta_a = safe_acos(a.cos_theta);
        let theta_b = safe_acos(b.cos_theta);
        let theta_d = angle_between(a.w, b.w);
        if (theta_d + theta_b).min(std::f32::consts::PI) <= theta_a {
            return a;
        }
        if (theta_d + theta_a).min(std::f32::consts::PI) <= theta_b {
            return b;
        }
        let theta_o = (theta_a + theta_d + theta_b) / 2.0;
        if theta_o >= std::f32::consts::PI {
            return Self::all();
        }
        let theta_r = theta_o - theta_a;
        let axis = a.w.cross(b.w);
        if axis.length_squared() == 0.0 {
            // Axes too close to turn one toward the other (the normals of coplanar emitters, one
            // rounded a bit differently; pbrt-v4 returns the whole sphere here, which had left
            // half the clusters of a grid of downward lights without a direction): b's cone lies
            // within θb + θd of a's axis. Opposite axes (dot < 0) are the whole sphere indeed.
            if a.w.dot(b.w) < 0.0 {
                return Self::all();
            }
            return Self { w: a.w, cos_theta: (theta_a.max(theta_b) + theta_d).min(std::f32::consts::PI).cos() };
        }
        let w = glam::Quat::from_axis_angle(axis.normalize(), theta_r) * a.w;
        Self { w: w.normalize(), cos_theta: theta_o.cos() }
    }
}

fn safe_acos(x: f32) -> f32 {
    x.clamp(-1.0, 1.0).acos()
}

fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

/// Numerically careful angle between unit vectors.
fn angle_between(a: Vec3, b: Vec3) -> f32 {
    if a.dot(b) < 0.0 {
        std::f32::consts::PI - 2.0 * ((a + b).length() / 2.0).clamp(-1.0, 1.0).asin()
    } else {
        2.0 * ((b - a).length() / 2.0).clamp(-1.0, 1.0).asin()
    }
}

/// Bounds of one light or a cluster.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightBounds {
    pub min: Vec3,
    pub max: Vec3,
    /// Emitted power (luminance-weighted flux).
    pub phi: f32,
    /// Normal cone of the emitters.
    pub w: Vec3,
    pub cos_theta_o: f32,
    /// Emission spread around each normal (cos; 0 = a hemisphere).
    pub cos_theta_e: f32,
    pub two_sided: bool,
    /// The falloff of a spot's bounds (None for a cluster or any other light): its importance is
    /// then the spot's own intensity in that direction, where the cone bound gives a spot's
    /// penumbra its full intensity out to the outer edge.
    pub spot: Option<SpotRamp>,
}

/// A spot's falloff as its importance follows it: (cos θ − `cos_outer`) · `inv_width`, clamped
/// to [0, 1], squared (the KHR_lights_punctual ramp that the spot shades with, `sample_light_point`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotRamp {
    /// A little below the outer cone's cosine (`SPOT_RAMP_MARGIN`), so that no direction the
    /// spot lights, rounded another way, is left without importance.
    pub cos_outer: f32,
    pub inv_width: f32,
}

impl SpotRamp {
    fn of(cos_inner: f32, cos_outer: f32) -> Self {
        Self { cos_outer: cos_outer - SPOT_RAMP_MARGIN, inv_width: 1.0 / (cos_inner - cos_outer).max(1e-4) }
    }

    /// The ramp at cos θ from the spot's direction, squared (0 outside the outer cone).
    fn falloff(&self, cos_theta: f32) -> f32 {
        let ramp = ((cos_theta - self.cos_outer) * self.inv_width).clamp(0.0, 1.0);
        ramp * ramp
    }
}

/// How far below the outer cone's cosine a spot's importance reaches: past the float rounding of
/// the direction, far below any light the ramp gives there (its square is below 1e-8).
const SPOT_RAMP_MARGIN: f32 = 1e-5;

fn luminance(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// The largest cos θ_e a spot's bounds take (θ_e ≥ 2.6°; pbrt-v4 takes 0.999 where its cosine
/// rounds to 1).
const SPOT_COS_THETA_E_MAX: f32 = 0.999;

/// Flux-like power of a light: what the power sampler is proportional to.
pub fn light_power(l: &GpuLight) -> f32 {
    let lum = luminance(l.emission);
    match l.kind & 0xff {
        LIGHT_TRIANGLE => {
            let sides = if l.kind & LIGHT_TWO_SIDED != 0 { 2.0 } else { 1.0 };
            std::f32::consts::PI * sides * l.a[3] * lum
        }
        LIGHT_POINT => 4.0 * std::f32::consts::PI * lum,
        LIGHT_SPOT => {
            // ∫ over the cone of the KHR_lights_punctual falloff (squared linear ramp in cos).
            let (cos_outer, cos_inner) = (l.b[3], l.c[0]);
            2.0 * std::f32::consts::PI * lum * ((1.0 - cos_inner) + (cos_inner - cos_outer) / 3.0)
        }
        _ => 0.0,
    }
}

impl LightBounds {
    pub fn of(l: &GpuLight) -> Self {
        let p = Vec3::new(l.a[0], l.a[1], l.a[2]);
        let phi = light_power(l);
        match l.kind & 0xff {
            LIGHT_TRIANGLE => {
                let e1 = Vec3::new(l.b[0], l.b[1], l.b[2]);
                let e2 = Vec3::new(l.c[0], l.c[1], l.c[2]);
                let (q, r) = (p + e1, p + e2);
                let s = if l.kind & LIGHT_PARALLELOGRAM != 0 { q + e2 } else { p };
                Self {
                    min: p.min(q).min(r).min(s),
                    max: p.max(q).max(r).max(s),
                    phi,
                    w: e1.cross(e2).normalize_or(Vec3::Z),
                    cos_theta_o: 1.0,
                    cos_theta_e: 0.0,
                    two_sided: l.kind & LIGHT_TWO_SIDED != 0,
                    spot: None,
                }
            }
            LIGHT_SPOT => {
                let (cos_outer, cos_inner) = (l.b[3], l.c[0]);
                let theta_e = safe_acos(cos_outer) - safe_acos(cos_inner);
                Self {
                    min: p,
                    max: p,
                    // As a point light of its intensity: the cone bounds its importance, so its
                    // power must not (a narrow spot's flux is a hundredth of that; pbrt-v4 does
                    // the same).
                    phi: 4.0 * std::f32::consts::PI * luminance(l.emission),
                    w: Vec3::new(l.b[0], l.b[1], l.b[2]).normalize_or(Vec3::Z),
                    cos_theta_o: cos_inner,
                    // Below 1 even without a soft edge: the importance is zero where the angle
                    // past the cone is not below θ_e, and inside the cone that angle is 0.
                    cos_theta_e: theta_e.cos().min(SPOT_COS_THETA_E_MAX),
                    two_sided: false,
                    spot: Some(SpotRamp::of(cos_inner, cos_outer)),
                }
            }
            _ => Self {
                min: p,
                max: p,
                phi,
                w: Vec3::Z,
                cos_theta_o: -1.0,
                cos_theta_e: 0.0,
                two_sided: false,
                spot: None,
            },
        }
    }

    pub fn union(a: &Self, b: &Self) -> Self {
        if a.phi == 0.0 {
            return *b;
        }
        if b.phi == 0.0 {
            return *a;
        }
        let cone = DirectionCone::union(
            DirectionCone { w: a.w, cos_theta: a.cos_theta_o },
            DirectionCone { w: b.w, cos_theta: b.cos_theta_o },
        );
        Self {
            min: a.min.min(b.min),
            max: a.max.max(b.max),
            phi: a.phi + b.phi,
            w: cone.w,
            cos_theta_o: cone.cos_theta,
            cos_theta_e: a.cos_theta_e.min(b.cos_theta_e),
            two_sided: a.two_sided || b.two_sided,
            spot: None,
        }
    }

    pub fn centroid(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// How much this cluster may contribute at `p` with normal `n` (zero normal: no cosine bound).
    pub fn importance(&self, p: Vec3, n: Vec3) -> f32 {
        let (min, max, w, two_sided, spot) = (self.min, self.max, self.w, self.two_sided, self.spot);
        importance(min, max, self.phi, w, self.cos_theta_o, self.cos_theta_e, two_sided, spot, p, n)
    }
}

/// cos(max(0, a − b)) from the sines and cosines of a and b.
fn cos_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        1.0
    } else {
        cos_a * cos_b + sin_a * sin_b
    }
}

/// sin(max(0, a − b)).
fn sin_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        0.0
    } else {
        sin_a * cos_b - cos_a * sin_b
    }
}

/// The importance function on plain values, so that it reads the same as its GLSL twin.
#[allow(clippy::too_many_arguments)]
pub fn importance(
    bmin: Vec3,
    bmax: Vec3,
    phi: f32,
    w: Vec3,
    cos_theta_o: f32,
    cos_theta_e: f32,
    two_sided: bool,
    spot: Option<SpotRamp>,
    p: Vec3,
    n: Vec3,
) -> f32 {
    if phi <= 0.0 {
        return 0.0;
    }
    let pc = (bmin + bmax) * 0.5;
    let radius = (bmax - bmin).length() * 0.5;
    let d2 = p.distance_squared(pc).max(radius);
    let wi = (p - pc).normalize_or_zero();
    let mut cos_theta_w = w.dot(wi);
    if two_sided {
        cos_theta_w = cos_theta_w.abs();
    }
    let sin_theta_w = safe_sqrt(1.0 - cos_theta_w * cos_theta_w);
    // The cone of directions from p that the bounding sphere subtends.
    let dist2 = p.distance_squared(pc);
    let cos_theta_b = if dist2 < radius * radius { -1.0 } else { safe_sqrt(1.0 - radius * radius / dist2) };
    let sin_theta_b = safe_sqrt(1.0 - cos_theta_b * cos_theta_b);
    let sin_theta_o = safe_sqrt(1.0 - cos_theta_o * cos_theta_o);
    let cos_theta_x = cos_sub_clamped(sin_theta_w, cos_theta_w, sin_theta_o, cos_theta_o);
    let sin_theta_x = sin_sub_clamped(sin_theta_w, cos_theta_w, sin_theta_o, cos_theta_o);
    let mut cos_theta_p = cos_sub_clamped(sin_theta_x, cos_theta_x, sin_theta_b, cos_theta_b);
    match spot {
        // A spot's own falloff instead of the cone bound's (its bounds are a point: θ_b = 0).
        Some(ramp) => {
            cos_theta_p = ramp.falloff(cos_theta_w);
            if cos_theta_p <= 0.0 {
                return 0.0;
            }
        }
        None if cos_theta_p <= cos_theta_e => return 0.0,
        None => {}
    }
    let mut importance = phi * cos_theta_p / d2;
    if n != Vec3::ZERO {
        // One-sided, where pbrt-v4 takes |cos|: its BSDFs may transmit; ours only reflect, and a
        // light sample below the vertex's geometric normal (the `n` here, turned toward the
        // viewer) contributes nothing (next-event estimation skips it), so a cluster whose
        // bounding sphere lies wholly below that horizon has no importance. wi points from the
        // cluster to p.
        let cos_theta_i = -wi.dot(n);
        let sin_theta_i = safe_sqrt(1.0 - cos_theta_i * cos_theta_i);
        importance *= cos_sub_clamped(sin_theta_i, cos_theta_i, sin_theta_b, cos_theta_b);
    }
    importance.max(0.0)
}

/// What `importance` derives from a cluster's bounds before it looks at the shading point, derived
/// once with the same operations (so the same bits): the centre, the radius of the bounding sphere,
/// the sine of the normal cone's angle. The twin's hierarchy keeps one per node.
#[derive(Clone, Copy, Debug)]
pub struct Cluster {
    pub center: Vec3,
    pub radius: f32,
    pub w: Vec3,
    pub phi: f32,
    pub cos_theta_o: f32,
    pub sin_theta_o: f32,
    pub cos_theta_e: f32,
    pub two_sided: bool,
    pub spot: Option<SpotRamp>,
}

impl From<&LightBounds> for Cluster {
    fn from(b: &LightBounds) -> Self {
        Cluster {
            center: (b.min + b.max) * 0.5,
            radius: (b.max - b.min).length() * 0.5,
            w: b.w,
            phi: b.phi,
            cos_theta_o: b.cos_theta_o,
            sin_theta_o: safe_sqrt(1.0 - b.cos_theta_o * b.cos_theta_o),
            cos_theta_e: b.cos_theta_e,
            two_sided: b.two_sided,
            spot: b.spot,
        }
    }
}

/// Four clusters as the SIMD lanes `importance4` computes in, field by field (structure of
/// arrays). The hierarchy keeps one per inner node, its children's: gathering fourteen fields
/// from four clusters into lanes at every step cost the walk more than the arithmetic.
#[derive(Clone, Copy, Debug)]
pub struct Cluster4 {
    center: [Vec4; 3],
    radius: Vec4,
    w: [Vec4; 3],
    phi: Vec4,
    cos_theta_o: Vec4,
    sin_theta_o: Vec4,
    cos_theta_e: Vec4,
    two_sided: BVec4A,
    /// Lanes whose cluster is a spot, and its ramp (`SpotRamp`; no ramp elsewhere).
    spot: BVec4A,
    spot_cos_outer: Vec4,
    spot_inv_width: Vec4,
}

impl Cluster4 {
    pub fn new(c: [&Cluster; 4]) -> Self {
        let lanes = |f: fn(&Cluster) -> f32| Vec4::new(f(c[0]), f(c[1]), f(c[2]), f(c[3]));
        Self {
            center: [lanes(|b| b.center.x), lanes(|b| b.center.y), lanes(|b| b.center.z)],
            radius: lanes(|b| b.radius),
            w: [lanes(|b| b.w.x), lanes(|b| b.w.y), lanes(|b| b.w.z)],
            phi: lanes(|b| b.phi),
            cos_theta_o: lanes(|b| b.cos_theta_o),
            sin_theta_o: lanes(|b| b.sin_theta_o),
            cos_theta_e: lanes(|b| b.cos_theta_e),
            two_sided: BVec4A::new(c[0].two_sided, c[1].two_sided, c[2].two_sided, c[3].two_sided),
            spot: BVec4A::new(c[0].spot.is_some(), c[1].spot.is_some(), c[2].spot.is_some(), c[3].spot.is_some()),
            spot_cos_outer: lanes(|b| b.spot.map_or(0.0, |s| s.cos_outer)),
            spot_inv_width: lanes(|b| b.spot.map_or(0.0, |s| s.inv_width)),
        }
    }
}

/// `importance` of four clusters at once, one per SIMD lane: the scalar function's operations in
/// its order, its branches as selects, so that each lane is bit for bit what `importance` returns
/// for its cluster (tests/light_samplers.rs checks it) at about the cost of one. The hierarchy's
/// walk weighs a node's (up to four) children in one call: most of its time.
#[inline(always)]
pub fn importance4(c: &Cluster4, p: Vec3, n: Vec3) -> [f32; 4] {
    let select = |mask: BVec4A, a: Vec4, b: Vec4| Vec4::select(mask, a, b);
    let (zero, one) = (Vec4::ZERO, Vec4::ONE);
    let safe_sqrt = |x: Vec4| x.max(zero).sqrt();
    let cos_sub_clamped = |sin_a: Vec4, cos_a: Vec4, sin_b: Vec4, cos_b: Vec4| {
        select(cos_a.cmpgt(cos_b), one, cos_a * cos_b + sin_a * sin_b)
    };
    let sin_sub_clamped = |sin_a: Vec4, cos_a: Vec4, sin_b: Vec4, cos_b: Vec4| {
        select(cos_a.cmpgt(cos_b), zero, sin_a * cos_b - cos_a * sin_b)
    };
    let Cluster4 {
        center,
        radius,
        w,
        phi,
        cos_theta_o,
        sin_theta_o,
        cos_theta_e,
        two_sided,
        spot,
        spot_cos_outer,
        spot_inv_width,
    } = *c;
    let (d_x, d_y, d_z) = (Vec4::splat(p.x) - center[0], Vec4::splat(p.y) - center[1], Vec4::splat(p.z) - center[2]);
    let dist2 = d_x * d_x + d_y * d_y + d_z * d_z;
    let d2 = dist2.max(radius);
    // normalize_or_zero: 1/length where finite and positive, else the zero vector.
    let rcp = one / dist2.sqrt();
    let normal = rcp.cmpgt(zero) & rcp.cmplt(Vec4::splat(f32::INFINITY));
    let (wi_x, wi_y, wi_z) =
        (select(normal, d_x * rcp, zero), select(normal, d_y * rcp, zero), select(normal, d_z * rcp, zero));
    let [w_x, w_y, w_z] = w;
    let cos_w = w_x * wi_x + w_y * wi_y + w_z * wi_z;
    let cos_theta_w = select(two_sided, cos_w.abs(), cos_w);
    let sin_theta_w = safe_sqrt(one - cos_theta_w * cos_theta_w);
    let cos_theta_b = select(dist2.cmplt(radius * radius), Vec4::splat(-1.0), safe_sqrt(one - radius * radius / dist2));
    let sin_theta_b = safe_sqrt(one - cos_theta_b * cos_theta_b);
    let cos_theta_x = cos_sub_clamped(sin_theta_w, cos_theta_w, sin_theta_o, cos_theta_o);
    let sin_theta_x = sin_sub_clamped(sin_theta_w, cos_theta_w, sin_theta_o, cos_theta_o);
    let cone_p = cos_sub_clamped(sin_theta_x, cos_theta_x, sin_theta_b, cos_theta_b);
    // A spot's own falloff (`SpotRamp::falloff`, op for op), in its lanes only; a group without
    // spots (every group of a scene without them) skips its arithmetic, which had made the maze's
    // `hierarchy` renders on the twin 6% slower (in pairs; with the branch 0.98 of before).
    let (cos_theta_p, culled) = if spot.any() {
        let ramp = ((cos_theta_w - spot_cos_outer) * spot_inv_width).max(zero).min(one);
        let cos_theta_p = select(spot, ramp * ramp, cone_p);
        (cos_theta_p, select_mask(spot, cos_theta_p.cmple(zero), cos_theta_p.cmple(cos_theta_e)))
    } else {
        (cone_p, cone_p.cmple(cos_theta_e))
    };
    let mut importance = phi * cos_theta_p / d2;
    if n != Vec3::ZERO {
        // One-sided, as `importance`.
        let cos_theta_i = -(wi_x * n.x + wi_y * n.y + wi_z * n.z);
        let sin_theta_i = safe_sqrt(one - cos_theta_i * cos_theta_i);
        importance *= cos_sub_clamped(sin_theta_i, cos_theta_i, sin_theta_b, cos_theta_b);
    }
    let none = phi.cmple(zero) | culled;
    select(none, zero, importance.max(zero)).to_array()
}

/// Lane by lane `a` where `mask`, else `b`.
fn select_mask(mask: BVec4A, a: BVec4A, b: BVec4A) -> BVec4A {
    (mask & a) | (!mask & b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Coplanar emitters' normals, one rounded a bit differently, have no cross product to turn
    /// one toward the other: their union keeps the direction (within the angle between them),
    /// where it had been the whole sphere; opposite normals still make the whole sphere.
    #[test]
    fn the_union_of_nearly_equal_cones_keeps_their_direction() {
        let down = Vec3::NEG_Y;
        let rounded = Vec3::new(0.0, -0.99999994, 0.0);
        assert_eq!(down.cross(rounded).length_squared(), 0.0, "the case no longer arises");
        let cone = |w, cos_theta| DirectionCone { w, cos_theta };
        for (a, b) in [(cone(down, 1.0), cone(rounded, 1.0)), (cone(down, 0.9), cone(rounded, 0.95))] {
            let u = DirectionCone::union(a, b);
            let theta = safe_acos(u.cos_theta);
            let needed = safe_acos(a.cos_theta).max(safe_acos(b.cos_theta));
            assert!(u.w == down && theta >= needed && theta < needed + 1e-3, "{a:?} ∪ {b:?} = {u:?}");
        }
        let up = cone(Vec3::Y, 1.0);
        assert_eq!(DirectionCone::union(cone(down, 1.0), up), DirectionCone::all());
    }

    fn spot(inner: f32, outer: f32) -> GpuLight {
        // At the origin, shining down.
        GpuLight {
            b: [0.0, -1.0, 0.0, outer.cos()],
            c: [inner.cos(), 0.0, 0.0, 0.0],
            emission: [5.0, 5.0, 5.0],
            kind: LIGHT_SPOT,
            ..Default::default()
        }
    }

    /// Below a spot, at `angle` from its axis, on a floor facing up.
    fn lit(angle: f32, light: &GpuLight) -> f32 {
        let p = Vec3::new(angle.tan() * 3.0, -3.0, 0.0);
        LightBounds::of(light).importance(p, Vec3::Y)
    }

    /// Inside its cone a spot is a point light of its intensity (pbrt-v4's spot bounds: the cone
    /// is the importance's to apply, so its power is not): a narrow cone's little flux had made
    /// it 1/134 as important as it is where it shines (the punctual scene's fireflies).
    #[test]
    fn a_spot_is_as_important_inside_its_cone_as_a_point_light_of_its_intensity() {
        let point = GpuLight { emission: [5.0, 5.0, 5.0], kind: LIGHT_POINT, ..Default::default() };
        for (inner, outer) in [(0.0, 0.3), (0.2, 0.25), (0.4, 0.5), (0.0, 0.8)] {
            let (s, p) = (lit(0.0, &spot(inner, outer)), lit(0.0, &point));
            assert!(p > 0.0 && (s - p).abs() <= 1e-6 * p, "cone {inner}–{outer}: {s} against {p}");
            assert_eq!(lit(outer + 0.2, &spot(inner, outer)), 0.0, "cone {inner}–{outer}: lit outside");
        }
    }

    /// In its penumbra a spot is as important as the light it gives there: a point light's
    /// importance times the squared ramp it shades with (`sample_light_point`), zero just past
    /// the outer cone; a cluster holding it and another light keeps the cone bound.
    #[test]
    fn a_spot_is_important_in_its_penumbra_as_it_shades_there() {
        use crate::lights::point::sample_light_point;
        let point = GpuLight { emission: [5.0, 5.0, 5.0], kind: LIGHT_POINT, ..Default::default() };
        let shaded = |angle: f32, light: &GpuLight| {
            let p = Vec3::new(angle.tan() * 3.0, -3.0, 0.0);
            let lp = sample_light_point(light, p, glam::Vec2::ZERO, false, |_, _| Vec3::ZERO).unwrap();
            lp.li.x
        };
        for (inner, outer) in [(0.0, 0.3), (0.2, 0.25), (0.4, 0.5), (0.0, 0.8)] {
            let s = spot(inner, outer);
            for k in 1..8 {
                let angle = inner + (outer - inner) * k as f32 / 8.0;
                let ramp = shaded(angle, &s) / shaded(angle, &point);
                let (is, ip) = (lit(angle, &s), lit(angle, &point));
                assert!(
                    ramp > 0.0 && (is - ramp * ip).abs() <= 0.02 * ramp * ip,
                    "{inner}–{outer} at {angle}: {is} vs {ramp} · {ip}"
                );
            }
            assert_eq!(lit(outer + 0.01, &s), 0.0, "cone {inner}–{outer}: lit outside");
            let cluster = LightBounds::union(&LightBounds::of(&s), &LightBounds::of(&point));
            assert_eq!(cluster.spot, None);
        }
    }

    /// A spot whose cone has no soft edge (inner = outer, as a glTF exporter may write) lights
    /// its cone, so the hierarchy must be able to choose it there: its importance is not zero.
    #[test]
    fn a_spot_without_a_soft_edge_is_important_inside_its_cone() {
        for (inner, outer) in [(0.4, 0.4), (0.6, 0.600_000_1)] {
            let hard = spot(inner, outer);
            for angle in [0.0, 0.2, 0.35] {
                assert!(lit(angle, &hard) > 0.0, "cone {inner}–{outer} at {angle}");
            }
            assert_eq!(lit(0.9, &hard), 0.0);
        }
    }

    /// The hierarchy is unbiased only if a light's bounds, and every cluster's above it, are
    /// important wherever it lights a point. For random lights of every kind (one- and two-sided
    /// triangles and parallelograms, points, spots with and without soft edges) and random shading
    /// points facing them, a light point that delivers radiance has nonzero importance, in the
    /// light's bounds and in their union with the previous light's. The hard-edged spots' zero
    /// importance inside their cones fails it.
    #[test]
    fn every_kind_of_light_is_important_wherever_it_lights() {
        let mut rng = crate::rng::Rng::seed(3, 1, 4);
        let mut r = move || rng.next_f32();
        let (mut lit_points, mut lights_by_kind) = (0, [0; 3]);
        let mut previous: Option<LightBounds> = None;
        for i in 0..3000 {
            let mut v = || Vec3::new(r(), r(), r()) * 2.0 - 1.0;
            let (corner, e1, e2, dir) = (v(), v(), v(), v().normalize_or(Vec3::NEG_Y));
            let light = match i % 3 {
                0 => {
                    let parallelogram = i % 2 == 0;
                    let area = e1.cross(e2).length() * if parallelogram { 1.0 } else { 0.5 };
                    let sides = if i % 5 < 2 { LIGHT_TWO_SIDED } else { 0 };
                    GpuLight {
                        a: [corner.x, corner.y, corner.z, area],
                        b: [e1.x, e1.y, e1.z, 0.0],
                        c: [e2.x, e2.y, e2.z, 0.0],
                        emission: [1.0, 2.0, 3.0],
                        kind: LIGHT_TRIANGLE | sides | if parallelogram { LIGHT_PARALLELOGRAM } else { 0 },
                    }
                }
                1 => GpuLight {
                    a: [corner.x, corner.y, corner.z, 0.0],
                    emission: [3.0; 3],
                    kind: LIGHT_POINT,
                    ..Default::default()
                },
                _ => {
                    let outer = 0.05 + 1.5 * r();
                    let inner = if i % 4 == 0 { outer } else { outer * r() };
                    GpuLight {
                        a: [corner.x, corner.y, corner.z, 0.0],
                        b: [dir.x, dir.y, dir.z, outer.cos()],
                        c: [inner.cos(), 0.0, 0.0, 0.0],
                        emission: [3.0; 3],
                        kind: LIGHT_SPOT,
                    }
                }
            };
            if light.kind & 0xff == LIGHT_TRIANGLE && light.a[3] <= 1e-4 {
                continue;
            }
            lights_by_kind[i % 3] += 1;
            let bounds = LightBounds::of(&light);
            let cluster = previous.map_or(bounds, |b| LightBounds::union(&b, &bounds));
            previous = Some(bounds);
            for _ in 0..40 {
                let p = Vec3::new(r(), r(), r()) * 6.0 - 3.0;
                let u = glam::Vec2::new(r(), r());
                let Some(lp) = crate::lights::sample_light_point(&light, p, u, false, |_, _| Vec3::ONE) else {
                    continue;
                };
                // A surface that faces the light point a little or a lot.
                let n = (lp.wi + (Vec3::new(r(), r(), r()) - 0.5) * 1.5).normalize_or(lp.wi);
                if lp.li.max_element() <= 0.0 || n.dot(lp.wi) <= 1e-3 {
                    continue;
                }
                lit_points += 1;
                assert!(
                    bounds.importance(p, n) > 0.0,
                    "{light:?} lights {p} (n {n}, wi {}) but is of no importance",
                    lp.wi
                );
                assert!(
                    cluster.importance(p, n) > 0.0,
                    "{light:?} lights {p} (n {n}) but its cluster {cluster:?} does not"
                );
            }
        }
        assert!(
            lit_points > 20_000 && lights_by_kind.iter().all(|&k| k > 900),
            "{lit_points} lit points, {lights_by_kind:?}"
        );
    }
}
