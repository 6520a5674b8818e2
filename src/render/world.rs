//! The render-time scene: shapes in world space, the acceleration
//! structure over their primitives, light sampling, and the second phase of
//! a hit (the shading frame, computed once for the hit that is kept).

use crate::accel::{Accel, AccelError, Hit, Primitive, SubdivMesh};
use crate::intersect::bezier_clip::{ClipPatch, DEFAULT_FLATNESS, prepare_patch};
use crate::math::{DVec2, DVec3, Frame, Mat3, Mat4, Ray, Vec2, Vec3};
use crate::render::BuildOptions;
use crate::render::bsdf::Bsdf;
use crate::render::light::{Distribution1d, Emitter, EnvSampler, envmap_dir, envmap_eval, envmap_uv};
use crate::render::texture::Texture;
use crate::scene::{Geometry, PatchIntersect, Scene};
use crate::surface::spline::{BezierPatch, ParamRect};
use crate::tessellate::TriMesh;
use crate::tessellate::patch::{Rate, ScreenCamera};

/// A shape transformed to world space.
#[derive(Clone, Debug)]
pub enum WorldGeometry {
    Mesh {
        positions: Vec<Vec3>,
        /// Empty: flat shading with the geometric normal.
        normals: Vec<Vec3>,
        uvs: Vec<Vec2>,
        indices: Vec<[u32; 3]>,
        /// Per triangle, its unit geometric normal (before `flip_normals`)
        /// and its ∂p/∂u (from the uvs; the first edge without them): what
        /// every hit on it needs, computed once.
        face_normals: Vec<Vec3>,
        face_dpdu: Vec<Vec3>,
        /// For a mesh whose every triangle is flat (no vertex normals, or
        /// three equal ones), each triangle's shading frame before
        /// `flip_normals`; empty otherwise (the frame is then built per hit).
        face_frames: Vec<Frame>,
        /// Area of each triangle, for emitter sampling.
        area_distribution: Distribution1d,
    },
    Sphere {
        center: Vec3,
        radius: f32,
        world_from_object: Mat4,
        /// The inverse of `world_from_object`, for the uv of hits.
        object_from_world: Mat4,
    },
    /// Bézier patches intersected by clipping: one primitive per clipping
    /// piece.
    Patches {
        /// World-space patches (control points transformed homogeneously).
        patches: Vec<BezierPatch>,
        /// Per patch, its rectangle in the source surface's parameters (the
        /// texture coordinates).
        domains: Vec<ParamRect>,
        /// Local primitive (piece) index → patch index.
        piece_patch: Vec<u32>,
        /// For an emitter: next-event sampling cells, [`EMITTER_CELLS`]² per
        /// patch over its (u, v) square, weighted by their area (see
        /// [`World::pdf_emitter_area`]).
        emitter_cells: Option<Distribution1d>,
    },
    /// A Catmull-Clark cage subdivided natively by the accel
    /// ([`Backend::EmbreeSubdiv`](crate::accel::Backend::EmbreeSubdiv)):
    /// hits are evaluated on the limit surface by [`Accel::eval_subdiv`].
    NativeSubdiv { num_faces: u32 },
}

/// Turns object-space `patches` into world-space clipping pieces: appends
/// one [`Primitive::Patch`] per piece to `prims` and the pieces to
/// `pieces`, and returns the shape's geometry and its surface area.
///
/// The control points are transformed homogeneously (`world_from_object`
/// applied to `(w x, w y, w z, w)`), exact for any projective map.
pub fn clip_geometry(
    patches: &[BezierPatch],
    domains: &[ParamRect],
    world_from_object: Mat4,
    prims: &mut Vec<Primitive>,
    pieces: &mut Vec<ClipPatch>,
) -> (WorldGeometry, f32) {
    clip_geometry_with(patches, domains, world_from_object, DEFAULT_FLATNESS, prims, pieces)
}

/// [`clip_geometry`] with the pre-splitting `flatness` of
/// [`prepare_patch`] (larger: fewer, bigger pieces; less memory, more
/// clipping steps per ray).
pub fn clip_geometry_with(
    patches: &[BezierPatch],
    domains: &[ParamRect],
    world_from_object: Mat4,
    flatness: f64,
    prims: &mut Vec<Primitive>,
    pieces: &mut Vec<ClipPatch>,
) -> (WorldGeometry, f32) {
    clip_geometry_by(patches, domains, world_from_object, |_| flatness, prims, pieces)
}

/// Patches smaller than this on screen (hull diagonal, pixels) are not
/// pre-split ([`screen_flatness`]).
pub const SMALL_PATCH_PIXELS: f64 = 16.0;

/// Pre-splitting by screen size: a world-space patch whose control hull
/// spans fewer than [`SMALL_PATCH_PIXELS`] pixels as seen by `camera` is
/// clipped whole (flatness 1: no split), others at [`DEFAULT_FLATNESS`].
/// Few rays reach a small patch, so its pieces would cost memory and
/// build time for little per-ray gain (benches/clip_scene.rs).
pub fn screen_flatness(camera: &ScreenCamera) -> impl Fn(&BezierPatch) -> f64 + '_ {
    move |patch| {
        let (lo, hi) = patch.bounds_f64();
        // Distance from the camera to the nearest point of the hull box.
        let d = (camera.position.clamp(lo, hi) - camera.position).length();
        let size = (hi - lo).length();
        if d > 0.0 && size * camera.pixels_per_unit(d) < SMALL_PATCH_PIXELS { 1.0 } else { DEFAULT_FLATNESS }
    }
}

/// [`clip_geometry`] with a pre-splitting flatness chosen per world-space
/// patch.
pub fn clip_geometry_by(
    patches: &[BezierPatch],
    domains: &[ParamRect],
    world_from_object: Mat4,
    flatness: impl Fn(&BezierPatch) -> f64,
    prims: &mut Vec<Primitive>,
    pieces: &mut Vec<ClipPatch>,
) -> (WorldGeometry, f32) {
    debug_assert_eq!(patches.len(), domains.len());
    let m = world_from_object.as_dmat4();
    let world: Vec<BezierPatch> = patches.iter().map(|p| p.transformed(&m)).collect();
    let mut piece_patch = Vec::new();
    let mut area = 0.0;
    for (k, patch) in world.iter().enumerate() {
        for piece in prepare_patch(patch, flatness(patch)) {
            prims.push(Primitive::Patch(pieces.len() as u32));
            pieces.push(piece);
            piece_patch.push(k as u32);
        }
        area += patch_area(patch);
    }
    (
        WorldGeometry::Patches {
            patches: world,
            domains: domains.to_vec(),
            piece_patch,
            emitter_cells: None,
        },
        area as f32,
    )
}

/// Cells per direction and patch of a clipped emitter's sampling grid.
pub const EMITTER_CELLS: usize = 4;

/// The sampling cells of clipped emitter patches: cell (k, i, j) is
/// `[i, i+1]/G × [j, j+1]/G` of patch k (index `(k G + j) G + i`, G =
/// [`EMITTER_CELLS`]), weighted by its area (2×2 Gauss–Legendre of
/// `|∂S/∂u × ∂S/∂v|`). Any positive weights keep the sampling unbiased; area
/// weights keep the pdf close to uniform by area.
fn emitter_cells(patches: &[BezierPatch]) -> Distribution1d {
    const G: usize = EMITTER_CELLS;
    // Gauss–Legendre 2-point nodes on [0, 1].
    let nodes = [0.5 - 0.5 / 3f64.sqrt(), 0.5 + 0.5 / 3f64.sqrt()];
    let mut weights = Vec::with_capacity(patches.len() * G * G);
    for patch in patches {
        for j in 0..G {
            for i in 0..G {
                let mut a = 0.0;
                for x in nodes {
                    for y in nodes {
                        let (u, v) = ((i as f64 + x) / G as f64, (j as f64 + y) / G as f64);
                        let (_, su, sv) = patch.eval_first_derivatives(u, v);
                        a += 0.25 * su.cross(sv).length();
                    }
                }
                weights.push((a / (G * G) as f64) as f32);
            }
        }
    }
    Distribution1d::new(&weights)
}

/// Area pdf of the cell sampling at patch `k`, parameters `uv`: the cell's
/// probability, uniform over its (u, v) square (density G²), divided by the
/// area element `|∂S/∂u × ∂S/∂v|`. Zero where the area element vanishes (a
/// collapsed edge: measure zero).
fn pdf_patch_area(cells: &Distribution1d, patch: &BezierPatch, k: usize, uv: DVec2) -> f32 {
    const G: usize = EMITTER_CELLS;
    let (_, su, sv) = patch.eval_first_derivatives(uv.x, uv.y);
    let jacobian = su.cross(sv).length();
    let cell = |x: f64| ((x * G as f64) as usize).min(G - 1);
    let pmf = cells.pmf((k * G + cell(uv.y)) * G + cell(uv.x)) as f64;
    if jacobian > 0.0 && pmf > 0.0 { (pmf * (G * G) as f64 / jacobian) as f32 } else { 0.0 }
}

/// Surface area of a patch: 8×8-point Gauss–Legendre quadrature of
/// `|∂S/∂u × ∂S/∂v|` (64 evaluations: it is computed for every clipped
/// patch at build time).
fn patch_area(patch: &BezierPatch) -> f64 {
    // Abramowitz & Stegun 25.4.30: 8-point nodes and weights on [-1, 1].
    const X: [f64; 4] =
        [0.183_434_642_495_65, 0.525_532_409_916_33, 0.796_666_477_413_63, 0.960_289_856_497_54];
    const W: [f64; 4] =
        [0.362_683_783_378_36, 0.313_706_645_877_89, 0.222_381_034_453_37, 0.101_228_536_290_38];
    let nodes: Vec<(f64, f64)> = X.iter().zip(W).flat_map(|(&x, w)| [(-x, w), (x, w)]).collect();
    let mut a = 0.0;
    for &(x, wx) in &nodes {
        for &(y, wy) in &nodes {
            // [-1, 1]² → [0, 1]² (Jacobian 1/4).
            let (_, su, sv) = patch.eval_first_derivatives(0.5 * (x + 1.0), 0.5 * (y + 1.0));
            a += wx * wy * su.cross(sv).length();
        }
    }
    0.25 * a
}

/// Point, unit normal (`∂S/∂u × ∂S/∂v`, the robust limit at collapsed
/// edges) and `∂S/∂u` of `patch` at `uv`, in f64 from the exact surface.
pub fn eval_patch_hit(patch: &BezierPatch, uv: Vec2) -> (DVec3, DVec3, DVec3) {
    let (u, v) = (uv.x as f64, uv.y as f64);
    let d = patch.eval_derivatives(u, v);
    let n = patch.normal_from(u, v, &d);
    (d.p, n, d.dpdu)
}

/// A triangle mesh in world space: appends its triangles to `prims` and
/// returns the world geometry with its total area. Every geometry that
/// renders as triangles (meshes, subdivision surfaces) goes through here.
fn world_mesh(mesh: &TriMesh, m: Mat4, prims: &mut Vec<Primitive>) -> (WorldGeometry, f32) {
    let positions: Vec<Vec3> = mesh.positions.iter().map(|&p| m.transform_point3(p)).collect();
    let nm = Mat3::from_mat4(m).inverse().transpose();
    let normals: Vec<Vec3> = mesh.normals.iter().map(|&n| (nm * n).normalize_or_zero()).collect();
    let n = mesh.indices.len();
    let (mut areas, mut face_normals, mut face_dpdu) =
        (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
    for tri in &mesh.indices {
        let p = tri.map(|i| positions[i as usize]);
        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
        areas.push(0.5 * e1.cross(e2).length());
        face_normals.push(e1.cross(e2).normalize_or_zero());
        face_dpdu.push(if mesh.uvs.is_empty() {
            e1
        } else {
            let [t0, t1, t2] = tri.map(|i| mesh.uvs[i as usize]);
            let (d1, d2) = (t1 - t0, t2 - t0);
            let det = d1.x * d2.y - d1.y * d2.x;
            if det.abs() > 1e-20 { (e1 * d2.y - e2 * d1.y) / det } else { e1 }
        });
        prims.push(Primitive::Triangle(p));
    }
    // Flat triangles: the shading normal is one vertex normal (or the
    // geometric one), so the whole frame is fixed per triangle.
    let flat = |tri: &[u32; 3]| {
        let n = tri.map(|i| normals[i as usize]);
        n[0] == n[1] && n[1] == n[2]
    };
    let face_frames = if normals.is_empty() || mesh.indices.iter().all(flat) {
        (0..n)
            .map(|f| {
                let ng = face_normals[f];
                let ns = if normals.is_empty() {
                    ng
                } else {
                    let ns = normals[mesh.indices[f][0] as usize].normalize_or_zero();
                    if ns == Vec3::ZERO { ng } else { ns }
                };
                Frame::from_normal_tangent(ns, face_dpdu[f])
            })
            .collect()
    } else {
        Vec::new()
    };
    let dist = Distribution1d::new(&areas);
    let area = dist.total();
    (
        WorldGeometry::Mesh {
            face_frames,
            positions,
            normals,
            uvs: mesh.uvs.clone(),
            indices: mesh.indices.clone(),
            face_normals,
            face_dpdu,
            area_distribution: dist,
        },
        area,
    )
}

/// One shape, ready to render.
#[derive(Clone, Debug)]
pub struct WorldShape {
    pub geometry: WorldGeometry,
    pub bsdf: u32,
    pub emitter: Option<u32>,
    pub flip_normals: bool,
    /// The first primitive index of this shape in the accel.
    pub first_prim: u32,
    pub area: f32,
    /// Whether anything reads the uv of its hits (a textured BSDF or
    /// emitter); see [`World::shading_interaction`]. Here, not in a
    /// per-shape `Vec<bool>` of the world: the hit's shape record is
    /// loaded anyway, and the separate table cost its pointer, length and
    /// bounds check per hit (76.78 -> 76.66 M instructions on the 32²
    /// callgrind run).
    reads_uv: bool,
}

/// The second phase of a hit: where, which way, and what material.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceInteraction {
    pub p: Vec3,
    pub t: f32,
    /// Geometric normal (flipped with `flip_normals`).
    pub ng: Vec3,
    /// Shading frame.
    pub frame: Frame,
    /// Surface coordinates; zero from [`World::shading_interaction`] on a
    /// shape where nothing reads them.
    pub uv: Vec2,
    pub shape: u32,
    /// The accel hit this interaction shades (its primitive and local
    /// parameters; the emitter pdf of clipped patches needs them).
    pub hit: Hit,
}

/// A sampled direction toward an emitter.
#[derive(Clone, Copy, Debug)]
pub struct EmitterSample {
    /// Unit direction from the shading point toward the emitter.
    pub wi: Vec3,
    /// Distance to the emitter point (`f32::INFINITY` for infinite emitters).
    pub dist: f32,
    /// Solid-angle pdf including the choice of the emitter (1 for deltas × choice).
    pub pdf: f32,
    /// Emitted radiance (or radiant intensity/irradiance term) divided by pdf.
    pub weight: Vec3,
    pub delta: bool,
}

/// Emitter samples of 8 shading points, lane-wise ([`World::sample_emitters8`]):
/// lane `i` holds a sample if `some[i]`; the other fields of a lane without
/// one are meaningless.
#[derive(Clone, Copy, Debug, Default)]
pub struct EmitterLanes {
    pub some: [bool; 8],
    pub delta: [bool; 8],
    pub wi: [[f32; 8]; 3],
    pub dist: [f32; 8],
    pub pdf: [f32; 8],
    pub weight: [[f32; 8]; 3],
}

impl EmitterLanes {
    /// Lane `i`'s sample.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Option<EmitterSample> {
        self.some[i].then(|| EmitterSample {
            wi: Vec3::new(self.wi[0][i], self.wi[1][i], self.wi[2][i]),
            dist: self.dist[i],
            pdf: self.pdf[i],
            weight: Vec3::new(self.weight[0][i], self.weight[1][i], self.weight[2][i]),
            delta: self.delta[i],
        })
    }

    /// Puts `s` in lane `i`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, s: Option<EmitterSample>) {
        self.some[i] = s.is_some();
        let Some(s) = s else { return };
        self.delta[i] = s.delta;
        self.dist[i] = s.dist;
        self.pdf[i] = s.pdf;
        for a in 0..3 {
            self.wi[a][i] = s.wi[a];
            self.weight[a][i] = s.weight[a];
        }
    }
}

/// An area emitter on a flat triangle mesh with constant radiance, in the
/// form its sampling needs (per triangle: the corners and the emitting-side
/// normal; no texture lookup). [`World::sample_emitter`] and
/// [`World::sample_emitters`] take this path for it, with the arithmetic
/// of [`World::sample_shape_point`], so the samples are the same bits.
#[derive(Clone, Debug)]
struct MeshLight {
    /// Per triangle its corners `p0, p1, p2` and emitting-side normal `n`
    /// as 12 floats, so [`MeshLight::sample8`] gathers one row per lane.
    corners: Vec<[f32; 12]>,
    area_distribution: Distribution1d,
    /// 1 / area.
    pdf_area: f32,
    radiance: Vec3,
    /// For a light of at most 8 triangles on an AVX2 CPU: the tables of
    /// [`MeshLight::sample8_avx2`] (the triangle pick and corner gathers as
    /// lane permutes); `None` takes the portable [`MeshLight::sample8`].
    #[cfg(target_arch = "x86_64")]
    small: Option<SmallLightTables>,
}

/// A light of at most 8 triangles as AVX2 permute tables: row `a` of
/// `corners` holds float `a` of [`MeshLight::corners`] for triangles 0..8,
/// `cdf_lo[t]` / `cdf_hi[t]` the cdf entries `t` and `t + 1` of its area
/// distribution (its counting search, `cdf` of at most 9 entries, ends at
/// `num_cdf`).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Debug)]
struct SmallLightTables {
    corners: [[f32; 8]; 12],
    cdf: [f32; 9],
    cdf_lo: [f32; 8],
    cdf_hi: [f32; 8],
    num_triangles: usize,
}

impl MeshLight {
    /// The fast form of `shape`'s emitter, if it has one: a mesh whose
    /// shading normal is fixed per triangle, with constant radiance.
    fn new(shape: &WorldShape, radiance: &Texture) -> Option<MeshLight> {
        let Texture::Constant(radiance) = radiance else { return None };
        let WorldGeometry::Mesh {
            positions,
            normals,
            indices,
            face_normals,
            face_frames,
            area_distribution,
            ..
        } = &shape.geometry
        else {
            return None;
        };
        if indices.is_empty() || (!normals.is_empty() && face_frames.is_empty()) {
            return None;
        }
        let flip = if shape.flip_normals { -1.0 } else { 1.0 };
        let mut light = MeshLight {
            corners: (0..indices.len())
                .map(|t| {
                    // The emitting side, as `sample_shape_point`.
                    let ng = face_normals[t] * flip;
                    let ns = if normals.is_empty() { ng } else { face_frames[t].n * flip };
                    let n = if ns.dot(ng) < 0.0 { -ng } else { ng };
                    let [p0, p1, p2] = indices[t].map(|i| positions[i as usize]);
                    let mut f = [0.0; 12];
                    for (k, p) in [p0, p1, p2, n].iter().enumerate() {
                        f[3 * k..3 * k + 3].copy_from_slice(&p.to_array());
                    }
                    f
                })
                .collect(),
            area_distribution: area_distribution.clone(),
            pdf_area: 1.0 / shape.area,
            radiance: *radiance,
            #[cfg(target_arch = "x86_64")]
            small: None,
        };
        #[cfg(target_arch = "x86_64")]
        {
            light.small = light.small_tables().filter(|_| crate::accel::traverse::has_avx2());
        }
        Some(light)
    }

    /// [`SmallLightTables`] for a light of at most 8 triangles.
    #[cfg(target_arch = "x86_64")]
    fn small_tables(&self) -> Option<SmallLightTables> {
        let n = self.corners.len();
        let cdf = self.area_distribution.cdf();
        if n > 8 || cdf.len() != n + 1 {
            return None;
        }
        let mut tables = SmallLightTables {
            corners: [[0.0; 8]; 12],
            cdf: [f32::INFINITY; 9],
            cdf_lo: [0.0; 8],
            cdf_hi: [0.0; 8],
            num_triangles: n,
        };
        for (t, tri) in self.corners.iter().enumerate() {
            for (a, row) in tables.corners.iter_mut().enumerate() {
                row[t] = tri[a];
            }
            tables.cdf_lo[t] = cdf[t];
            tables.cdf_hi[t] = cdf[t + 1];
        }
        tables.cdf[..n + 1].copy_from_slice(cdf);
        Some(tables)
    }

    /// An emitter point for shading point `p` and random numbers `u`,
    /// before the emitter choice: direction, distance, solid-angle pdf and
    /// weight, or `None` (as [`World::sample_emitter`]'s area case).
    #[inline]
    fn sample(&self, p: Vec3, u: Vec2) -> Option<EmitterSample> {
        let (t, ux) = self.area_distribution.sample(u.x);
        let su = ux.sqrt();
        let (b1, b2) = (1.0 - su, u.y * su);
        let b0 = 1.0 - b1 - b2;
        let c = |k: usize| Vec3::from_slice(&self.corners[t][3 * k..3 * k + 3]);
        let q = c(0) * b0 + c(1) * b1 + c(2) * b2;
        let v = q - p;
        let d2 = v.length_squared();
        let dist = d2.sqrt();
        let wi = v / dist;
        let cos = -c(3).dot(wi);
        if cos <= 0.0 || d2 == 0.0 {
            return None;
        }
        let pdf = d2 * self.pdf_area / cos;
        Some(EmitterSample { wi, dist, pdf, weight: self.radiance / pdf, delta: false })
    }

    /// [`MeshLight::sample`] for 8 points at once, then
    /// [`finish_emitter_sample`] with a choice probability of 1 (the light
    /// is the only emitter), as 8-lane loops the compiler vectorises (same
    /// operations per lane, so the same bits; `x * 1` and `x / 1` are `x`).
    fn sample8(&self, p: &[Vec3; 8], u: &[Vec2; 8], out: &mut [Option<EmitterSample>]) {
        let px: [[f32; 8]; 3] = std::array::from_fn(|a| std::array::from_fn(|i| p[i][a]));
        let uv: [[f32; 8]; 2] = std::array::from_fn(|a| std::array::from_fn(|i| u[i][a]));
        let mut lanes = EmitterLanes::default();
        self.sample8_lanes(&px, &uv, &mut lanes);
        for (i, o) in out.iter_mut().enumerate().take(8) {
            *o = lanes.get(i);
        }
    }

    /// [`MeshLight::sample8`] with its points and random numbers and its
    /// samples lane-wise (`p[a][i]`: coordinate `a` of point `i`).
    fn sample8_lanes(&self, p: &[[f32; 8]; 3], u: &[[f32; 8]; 2], out: &mut EmitterLanes) {
        // Triangle choice and corners (scalar gathers)
        let mut su = [0.0f32; 8];
        let uy = &u[1];
        let mut c = [[0.0f32; 8]; 12];
        let px = p;
        for i in 0..8 {
            let (t, ux) = self.area_distribution.sample(u[0][i]);
            su[i] = ux;
            let tri = &self.corners[t];
            for (a, c) in c.iter_mut().enumerate() {
                c[i] = tri[a];
            }
        }
        // The point, direction and pdf, lane-wise
        let (wi, dist, pdf, ok) = (&mut out.wi, &mut out.dist, &mut out.pdf, &mut out.some);
        for i in 0..8 {
            let su = su[i].sqrt();
            let (b1, b2) = (1.0 - su, uy[i] * su);
            let b0 = 1.0 - b1 - b2;
            let mut v = [0.0f32; 3];
            for (a, v) in v.iter_mut().enumerate() {
                *v = c[a][i] * b0 + c[3 + a][i] * b1 + c[6 + a][i] * b2 - px[a][i];
            }
            let d2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            let d = d2.sqrt();
            for a in 0..3 {
                wi[a][i] = v[a] / d;
            }
            let cos = -(c[9][i] * wi[0][i] + c[10][i] * wi[1][i] + c[11][i] * wi[2][i]);
            ok[i] = cos > 0.0 && d2 != 0.0;
            dist[i] = d;
            pdf[i] = d2 * self.pdf_area / cos;
        }
        // The weight and `finish_emitter_sample`'s test, lane-wise
        let weight = &mut out.weight;
        let radiance = self.radiance.to_array();
        for i in 0..8 {
            for c in 0..3 {
                weight[c][i] = radiance[c] / pdf[i];
            }
            let finite = weight[0][i].is_finite() & weight[1][i].is_finite() & weight[2][i].is_finite();
            ok[i] &= !(pdf[i].is_nan() | (pdf[i] <= 0.0)) & finite;
        }
        out.delta = [false; 8];
    }
}

/// [`MeshLight::sample8`]'s results in AVX2 registers ([`sample8_avx2_core`]):
/// lane `i` holds a sample if bit `i` of `ok` is set.
#[cfg(target_arch = "x86_64")]
struct Avx2Samples {
    wi: [std::arch::x86_64::__m256; 3],
    dist: std::arch::x86_64::__m256,
    pdf: std::arch::x86_64::__m256,
    weight: [std::arch::x86_64::__m256; 3],
    ok: u32,
}

/// The arithmetic of [`sample8_avx2`] and [`sample8_avx2_lanes`] from
/// lane-wise points `p` and random numbers `u`; inlined into both. (With
/// AVX2 enabled here too: the closures of a core without it are compiled
/// without it, each intrinsic an outlined call: +0.6 M instructions.)
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn sample8_avx2_core(
    light: &MeshLight,
    tables: &SmallLightTables,
    p: &[[f32; 8]; 3],
    u: &[[f32; 8]; 2],
) -> Avx2Samples {
    use std::arch::x86_64::*;
    // SAFETY: the caller enables AVX2.
    unsafe {
        // 8 floats in bounds.
        let ld = |a: &[f32; 8]| _mm256_loadu_ps(a.as_ptr());
        let (ux, uy) = (ld(&u[0]), ld(&u[1]));
        let zero = _mm256_setzero_ps();

        // Triangle choice: `Distribution1d::sample`'s count of cdf entries <= u
        let mut below = _mm256_setzero_si256();
        for &c in &tables.cdf[..tables.num_triangles + 1] {
            // The compare's all-ones lanes are -1: subtracting counts them.
            let le = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(_mm256_set1_ps(c), ux));
            below = _mm256_sub_epi32(below, le);
        }
        let t = _mm256_min_epi32(
            _mm256_max_epi32(_mm256_sub_epi32(below, _mm256_set1_epi32(1)), _mm256_setzero_si256()),
            _mm256_set1_epi32(tables.num_triangles as i32 - 1),
        );
        let cdf_t = _mm256_permutevar8x32_ps(ld(&tables.cdf_lo), t);
        let w = _mm256_sub_ps(_mm256_permutevar8x32_ps(ld(&tables.cdf_hi), t), cdf_t);
        // ((u - cdf[t]) / w).clamp(0, 1 - eps) if w > 0, else 0: `max(0, x)`
        // and `min(hi, x)` keep x on NaN and on equality, as `clamp`.
        let r = _mm256_div_ps(_mm256_sub_ps(ux, cdf_t), w);
        let r = _mm256_min_ps(_mm256_set1_ps(1.0 - f32::EPSILON), _mm256_max_ps(zero, r));
        let r = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(w, zero), r);
        let c: [__m256; 12] = std::array::from_fn(|a| _mm256_permutevar8x32_ps(ld(&tables.corners[a]), t));

        // The point, direction and pdf
        let one = _mm256_set1_ps(1.0);
        let su = _mm256_sqrt_ps(r);
        let (b1, b2) = (_mm256_sub_ps(one, su), _mm256_mul_ps(uy, su));
        let b0 = _mm256_sub_ps(_mm256_sub_ps(one, b1), b2);
        let v: [__m256; 3] = std::array::from_fn(|a| {
            let q = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(c[a], b0), _mm256_mul_ps(c[3 + a], b1)),
                _mm256_mul_ps(c[6 + a], b2),
            );
            _mm256_sub_ps(q, ld(&p[a]))
        });
        let d2 = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(v[0], v[0]), _mm256_mul_ps(v[1], v[1])),
            _mm256_mul_ps(v[2], v[2]),
        );
        let d = _mm256_sqrt_ps(d2);
        let wi: [__m256; 3] = std::array::from_fn(|a| _mm256_div_ps(v[a], d));
        let dot = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(c[9], wi[0]), _mm256_mul_ps(c[10], wi[1])),
            _mm256_mul_ps(c[11], wi[2]),
        );
        let cos = _mm256_xor_ps(dot, _mm256_set1_ps(-0.0));
        let pdf = _mm256_div_ps(_mm256_mul_ps(d2, _mm256_set1_ps(light.pdf_area)), cos);

        // The weight and the tests of `sample` and `finish_emitter_sample`:
        // cos > 0, d2 != 0, pdf > 0 (not NaN), every weight finite
        let radiance = light.radiance.to_array();
        let weight: [__m256; 3] = std::array::from_fn(|k| _mm256_div_ps(_mm256_set1_ps(radiance[k]), pdf));
        let abs = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff));
        let inf = _mm256_set1_ps(f32::INFINITY);
        let mut ok =
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(cos, zero), _mm256_cmp_ps::<_CMP_NEQ_OQ>(d2, zero));
        ok = _mm256_and_ps(ok, _mm256_cmp_ps::<_CMP_GT_OQ>(pdf, zero));
        for w in &weight {
            ok = _mm256_and_ps(ok, _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_and_ps(*w, abs), inf));
        }
        let ok = _mm256_movemask_ps(ok) as u32;
        Avx2Samples { wi, dist: d, pdf, weight, ok }
    }
}

/// [`sample8_avx2`] with its points, random numbers and samples
/// lane-wise, as [`MeshLight::sample8_lanes`]: the registers are stored
/// as they are, without the transpose to one sample per lane.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline(never)]
unsafe fn sample8_avx2_lanes(
    light: &MeshLight,
    tables: &SmallLightTables,
    p: &[[f32; 8]; 3],
    u: &[[f32; 8]; 2],
    out: &mut EmitterLanes,
) {
    use std::arch::x86_64::*;
    // SAFETY: AVX2 is enabled here.
    let r = unsafe { sample8_avx2_core(light, tables, p, u) };
    // SAFETY: 8 floats in bounds each.
    let st = |a: &mut [f32; 8], v: __m256| unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) };
    for k in 0..3 {
        st(&mut out.wi[k], r.wi[k]);
        st(&mut out.weight[k], r.weight[k]);
    }
    st(&mut out.dist, r.dist);
    st(&mut out.pdf, r.pdf);
    out.some = std::array::from_fn(|i| r.ok >> i & 1 != 0);
    out.delta = [false; 8];
}

/// [`MeshLight::sample8`] with AVX2, for a light with [`SmallLightTables`]:
/// the same operations per lane in 8-wide registers (so the same bits; no
/// FMA contraction), the counting search of [`Distribution1d::sample`] as
/// lane compares, and the triangle's cdf entries and corners picked by
/// lane permutes instead of scalar gathers.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline(never)]
unsafe fn sample8_avx2(
    light: &MeshLight,
    tables: &SmallLightTables,
    p: &[Vec3; 8],
    u: &[Vec2; 8],
    out: &mut [Option<EmitterSample>],
) {
    use std::arch::x86_64::*;
    // Lanes of u.x, u.y and p (loads of the inputs, deinterleaved in place)
    let mut uv = [[0.0f32; 8]; 2];
    let mut px = [[0.0f32; 8]; 3];
    for i in 0..8 {
        uv[0][i] = u[i].x;
        uv[1][i] = u[i].y;
        px[0][i] = p[i].x;
        px[1][i] = p[i].y;
        px[2][i] = p[i].z;
    }
    // SAFETY: AVX2 is enabled here.
    let r = unsafe { sample8_avx2_core(light, tables, &px, &uv) };
    // Lane outputs: an 8×8 transpose turns the 8 fields (wi, dist, pdf,
    // weight) across lanes into one row of fields per lane
    let Avx2Samples { wi, dist, pdf, weight, ok } = r;
    let r = [wi[0], wi[1], wi[2], dist, pdf, weight[0], weight[1], weight[2]];
    let t: [__m256; 8] = std::array::from_fn(|k| {
        let (a, b) = (r[k & !1], r[k | 1]);
        if k & 1 == 0 { _mm256_unpacklo_ps(a, b) } else { _mm256_unpackhi_ps(a, b) }
    });
    let s = [
        _mm256_shuffle_ps::<0x44>(t[0], t[2]),
        _mm256_shuffle_ps::<0xee>(t[0], t[2]),
        _mm256_shuffle_ps::<0x44>(t[1], t[3]),
        _mm256_shuffle_ps::<0xee>(t[1], t[3]),
        _mm256_shuffle_ps::<0x44>(t[4], t[6]),
        _mm256_shuffle_ps::<0xee>(t[4], t[6]),
        _mm256_shuffle_ps::<0x44>(t[5], t[7]),
        _mm256_shuffle_ps::<0xee>(t[5], t[7]),
    ];
    for (i, o) in out.iter_mut().enumerate().take(8) {
        let row = if i < 4 {
            _mm256_permute2f128_ps::<0x20>(s[i], s[i + 4])
        } else {
            _mm256_permute2f128_ps::<0x31>(s[i - 4], s[i])
        };
        let mut f = [0.0f32; 8];
        // SAFETY: 8 floats in bounds.
        unsafe { _mm256_storeu_ps(f.as_mut_ptr(), row) };
        *o = (ok >> i & 1 != 0).then_some(EmitterSample {
            wi: Vec3::new(f[0], f[1], f[2]),
            dist: f[3],
            pdf: f[4],
            weight: Vec3::new(f[5], f[6], f[7]),
            delta: false,
        });
    }
}

/// [`World::prim_shape`] from `prim_order`, the `(first_prim, shape)`
/// pairs sorted by `first_prim` (native subdivision faces are numbered
/// after all other primitives): each primitive's shape is the last one
/// starting at or before it, so shapes with no primitives lose to the next.
fn prim_shapes(prim_order: &[(u32, u32)], num_primitives: usize) -> Vec<u32> {
    // Later entries overwrite earlier ones at a shared start, as the
    // binary search picks the last shape starting at or before `prim`.
    let mut table = vec![0; num_primitives];
    for (k, &(p, shape)) in prim_order.iter().enumerate() {
        let end = prim_order.get(k + 1).map_or(num_primitives, |&(q, _)| q as usize).min(num_primitives);
        table[(p as usize).min(end)..end].fill(shape);
    }
    table
}

/// [`WorldShape::reads_uv`] of a shape with BSDF `bsdf` and emitter
/// `emitter`.
fn shape_reads_uv(bsdf: u32, emitter: Option<u32>, bsdfs: &[Bsdf], emitters: &[Emitter]) -> bool {
    let bsdf = bsdfs.get(bsdf as usize).is_none_or(Bsdf::reads_uv);
    let emitter = emitter.is_some_and(|e| match &emitters[e as usize] {
        Emitter::Area { radiance, .. } => !radiance.is_constant(),
        _ => true,
    });
    bsdf || emitter
}

/// A scene prepared for rendering.
pub struct World {
    pub shapes: Vec<WorldShape>,
    pub bsdfs: Vec<Bsdf>,
    pub emitters: Vec<Emitter>,
    env_samplers: Vec<Option<EnvSampler>>,
    /// Per emitter, its [`MeshLight`] form if it has one (built with
    /// `emitters`; missing entries take the general path).
    mesh_lights: Vec<Option<MeshLight>>,
    /// Indices of emitters reached by escaping rays (constant, envmap).
    pub infinite: Vec<u32>,
    pub accel: Accel,
    pub num_primitives: usize,
    /// Each primitive's shape (4 B per primitive, within the budget's
    /// [`crate::scene::budget::RENDER_BYTES_PER_PRIMITIVE`]), so
    /// [`World::shape_of`] is one load.
    prim_shape: Vec<u32>,
    /// Radius of a sphere around the scene (for directional lights' offsets).
    pub scene_radius: f32,
}

impl World {
    /// Transforms every shape to world space and builds the default BVH.
    pub fn build(scene: &Scene) -> World {
        Self::build_with(scene, &BuildOptions::default()).expect("the default backend is always available")
    }

    /// Transforms every shape to world space and builds the accel chosen in
    /// `options`.
    pub fn build_with(scene: &Scene, options: &BuildOptions) -> Result<World, AccelError> {
        let mut prims = Vec::new();
        let mut pieces: Vec<ClipPatch> = Vec::new();
        let mut shapes = Vec::with_capacity(scene.shapes.len());
        let mut subdivs: Vec<(usize, SubdivMesh)> = Vec::new();
        for shape in &scene.shapes {
            let m = shape.world_from_object;
            let first_prim = prims.len() as u32;
            let (geometry, area) = match &shape.geometry {
                Geometry::Mesh(mesh) => world_mesh(mesh, m, &mut prims),
                Geometry::Subdiv(sd) if options.backend.native_subdiv() => {
                    if shape.emitter.is_some() {
                        return Err(AccelError::Unsupported(format!(
                            "{}: an area emitter on a subdivision shape needs a tessellating --accel",
                            shape.loc
                        )));
                    }
                    let mut mesh = SubdivMesh::from_cage(&sd.cage, &sd.options, m, options.subdiv_rate)
                        .map_err(|e| AccelError::Unsupported(format!("{}: {e}", shape.loc)))?;
                    if sd.flip_tex_coords {
                        // Linear in v, so it commutes with subdivision.
                        mesh.uvs.iter_mut().for_each(|t| t.y = 1.0 - t.y);
                    }
                    let num_faces = mesh.num_faces() as u32;
                    subdivs.push((shapes.len(), mesh));
                    // Area only serves emitter sampling, refused above.
                    (WorldGeometry::NativeSubdiv { num_faces }, 0.0)
                }
                Geometry::Subdiv(sd) => world_mesh(&sd.mesh, m, &mut prims),
                // The tessellation is built here, on first use: a clip
                // render never builds it.
                Geometry::Patches(g) => match options.intersect.unwrap_or(g.intersect) {
                    PatchIntersect::Tessellate => world_mesh(g.mesh(), m, &mut prims),
                    PatchIntersect::Clip => match &g.rate {
                        Rate::Screen { camera, .. } => clip_geometry_by(
                            &g.patches,
                            &g.domains,
                            m,
                            screen_flatness(camera),
                            &mut prims,
                            &mut pieces,
                        ),
                        _ => clip_geometry(&g.patches, &g.domains, m, &mut prims, &mut pieces),
                    },
                },
                Geometry::Sphere { center, radius } => {
                    let c = m.transform_point3(*center);
                    let r = *radius * m.transform_vector3(Vec3::X).length();
                    prims.push(Primitive::Sphere { center: c, radius: r });
                    (
                        WorldGeometry::Sphere {
                            center: c,
                            radius: r,
                            world_from_object: m,
                            object_from_world: m.inverse(),
                        },
                        4.0 * std::f32::consts::PI * r * r,
                    )
                }
            };
            let mut geometry = geometry;
            if let WorldGeometry::Patches { patches, emitter_cells: cells, .. } = &mut geometry
                && shape.emitter.is_some()
            {
                *cells = Some(emitter_cells(patches));
            }
            shapes.push(WorldShape {
                geometry,
                bsdf: shape.bsdf,
                emitter: shape.emitter,
                flip_normals: shape.flip_normals,
                first_prim,
                area,
                reads_uv: shape_reads_uv(shape.bsdf, shape.emitter, &scene.bsdfs, &scene.emitters),
            });
        }
        // Native subdivision faces come after all primitives.
        let mut next = prims.len() as u32;
        for (s, mesh) in &subdivs {
            shapes[*s].first_prim = next;
            next += mesh.num_faces() as u32;
        }
        let meshes: Vec<SubdivMesh> = subdivs.into_iter().map(|(_, m)| m).collect();
        let bounds = prims.iter().fold(crate::math::Aabb::EMPTY, |b, p| b.union(p.bounds(&pieces)));
        let bounds = meshes
            .iter()
            .flat_map(|m| m.positions.iter())
            .fold(bounds, |b, &p| b.union(crate::math::Aabb { min: p, max: p }));
        let accel = Accel::build_scene(&prims, pieces.into(), &meshes, options.backend)?;
        let mut prim_order: Vec<(u32, u32)> =
            shapes.iter().enumerate().map(|(i, s)| (s.first_prim, i as u32)).collect();
        prim_order.sort_by_key(|&(p, i)| (p, i));
        let scene_radius = if bounds.is_empty() { 1.0 } else { 0.5 * bounds.diagonal().length() + 1.0 };
        let env_samplers = scene
            .emitters
            .iter()
            .map(|e| match e {
                Emitter::EnvMap { image, .. } => Some(EnvSampler::new(image)),
                _ => None,
            })
            .collect();
        let mesh_lights = scene
            .emitters
            .iter()
            .map(|e| match e {
                Emitter::Area { shape, radiance } => MeshLight::new(&shapes[*shape as usize], radiance),
                _ => None,
            })
            .collect();
        let infinite = scene
            .emitters
            .iter()
            .enumerate()
            .filter(|(_, e)| matches!(e, Emitter::Constant { .. } | Emitter::EnvMap { .. }))
            .map(|(i, _)| i as u32)
            .collect();
        Ok(World {
            shapes,
            bsdfs: scene.bsdfs.clone(),
            emitters: scene.emitters.clone(),
            env_samplers,
            mesh_lights,
            infinite,
            num_primitives: accel.num_primitives(),
            prim_shape: prim_shapes(&prim_order, accel.num_primitives()),
            accel,
            scene_radius,
        })
    }

    /// The shape owning primitive `prim`.
    #[inline]
    fn shape_of(&self, prim: u32) -> usize {
        self.prim_shape[prim as usize] as usize
    }

    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceInteraction> {
        self.accel.intersect(ray).map(|h| self.interaction(ray, &h))
    }

    /// The shading frame of a kept hit.
    pub fn interaction(&self, ray: &Ray, hit: &Hit) -> SurfaceInteraction {
        self.interaction_outlined(ray, hit, self.shape_of(hit.prim), true)
    }

    /// [`World::interaction`] for shading: the same, except that `uv` is
    /// left zero on shapes where nothing reads it (constant BSDF and
    /// emitter textures), which saves a sphere's `atan2` and `acos` and a
    /// mesh's uv fetches. The image does not change. Written into `out`
    /// (a path's own interaction) from each arm: returning it made both
    /// arms meet in a stack temporary, built by 4–16-byte stores and then
    /// copied by 32-byte loads that miss store forwarding (~6% of the
    /// tile code's time in `perf -e cpu-clock`).
    #[inline(always)]
    pub fn shading_interaction(&self, ray: &Ray, hit: &Hit, out: &mut SurfaceInteraction) {
        let si = self.shape_of(hit.prim);
        let shape = &self.shapes[si];
        let want_uv = shape.reads_uv;
        if matches!(shape.geometry, WorldGeometry::Mesh { .. }) {
            // Mesh hits (most hits) inline: the call and the general
            // function's other arms cost ~40 instructions per hit.
            *out = self.interaction_of(ray, hit, si, want_uv);
        } else {
            *out = self.interaction_outlined(ray, hit, si, want_uv);
        }
    }

    #[inline(never)]
    fn interaction_outlined(&self, ray: &Ray, hit: &Hit, si: usize, want_uv: bool) -> SurfaceInteraction {
        self.interaction_of(ray, hit, si, want_uv)
    }

    /// The interaction at a hit on shape `si`, with its uv when `want_uv`
    /// (zero otherwise).
    #[inline(always)]
    fn interaction_of(&self, ray: &Ray, hit: &Hit, si: usize, want_uv: bool) -> SurfaceInteraction {
        let shape = &self.shapes[si];
        let local = hit.prim - shape.first_prim;
        let flip = if shape.flip_normals { -1.0 } else { 1.0 };
        match &shape.geometry {
            WorldGeometry::Mesh {
                positions,
                normals,
                uvs,
                indices,
                face_normals,
                face_dpdu,
                face_frames,
                ..
            } => {
                // Plain indexing: `[u32; 3]::map` over slices is not always
                // inlined, and this runs once per kept hit.
                let local = local as usize;
                let [i0, i1, i2] = indices[local];
                let (i0, i1, i2) = (i0 as usize, i1 as usize, i2 as usize);
                let (p0, p1, p2) = (positions[i0], positions[i1], positions[i2]);
                let (b1, b2) = (hit.uv.x, hit.uv.y);
                let b0 = 1.0 - b1 - b2;
                let p = p0 * b0 + p1 * b1 + p2 * b2;
                let ng = face_normals[local] * flip;
                let uv = if !want_uv {
                    Vec2::ZERO
                } else if uvs.is_empty() {
                    Vec2::new(b1, b2)
                } else {
                    uvs[i0] * b0 + uvs[i1] * b1 + uvs[i2] * b2
                };
                let frame = if let Some(f) = face_frames.get(local) {
                    // Negating n before building the frame negates n and t.
                    Frame { s: f.s, t: f.t * flip, n: f.n * flip }
                } else {
                    let ns = if normals.is_empty() {
                        ng
                    } else {
                        let (n0, n1, n2) = (normals[i0], normals[i1], normals[i2]);
                        let n = (n0 * b0 + n1 * b1 + n2 * b2).normalize_or_zero() * flip;
                        if n == Vec3::ZERO { ng } else { n }
                    };
                    Frame::from_normal_tangent(ns, face_dpdu[local])
                };
                SurfaceInteraction { p, t: hit.t, ng, frame, uv, shape: si as u32, hit: *hit }
            }
            WorldGeometry::Patches { patches, domains, piece_patch, .. } => {
                let k = piece_patch[local as usize] as usize;
                let (p, n, dpdu) = eval_patch_hit(&patches[k], hit.uv);
                let n = n.as_vec3() * flip;
                let (u, v) = domains[k].map(hit.uv.x as f64, hit.uv.y as f64);
                SurfaceInteraction {
                    p: p.as_vec3(),
                    t: hit.t,
                    ng: n,
                    frame: Frame::from_normal_tangent(n, dpdu.as_vec3()),
                    uv: Vec2::new(u as f32, v as f32),
                    shape: si as u32,
                    hit: *hit,
                }
            }
            WorldGeometry::NativeSubdiv { .. } => {
                let e = self.accel.eval_subdiv(hit).expect("native subdivision faces are evaluable");
                // The hit lies on Embree's tessellation; shade with the
                // exact limit normal there.
                let n = e.dpdu.cross(e.dpdv).normalize_or_zero() * flip;
                let n = if n == Vec3::ZERO { -ray.d.normalize() } else { n };
                SurfaceInteraction {
                    p: ray.at(hit.t),
                    t: hit.t,
                    ng: n,
                    frame: Frame::from_normal_tangent(n, e.dpdu),
                    uv: e.uv.unwrap_or(hit.uv),
                    shape: si as u32,
                    hit: *hit,
                }
            }
            WorldGeometry::Sphere { center, radius, world_from_object, object_from_world } => {
                let dir = (ray.at(hit.t) - *center).normalize_or_zero();
                let p = *center + dir * *radius;
                let n = dir * flip;
                // Mitsuba's sphere uv: (phi / 2pi, theta / pi) in object space.
                let lo = object_from_world.transform_vector3(dir).normalize_or_zero();
                let uv = if want_uv {
                    let phi = lo.y.atan2(lo.x);
                    let phi = if phi < 0.0 { phi + 2.0 * std::f32::consts::PI } else { phi };
                    Vec2::new(
                        phi / (2.0 * std::f32::consts::PI),
                        lo.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI,
                    )
                } else {
                    Vec2::ZERO
                };
                let dpdu = world_from_object.transform_vector3(Vec3::new(-lo.y, lo.x, 0.0));
                SurfaceInteraction {
                    p,
                    t: hit.t,
                    ng: n,
                    frame: Frame::from_normal_tangent(n, dpdu),
                    uv,
                    shape: si as u32,
                    hit: *hit,
                }
            }
        }
    }

    /// Whether `si` lies on an area emitter ([`World::emitted`] is zero
    /// everywhere else).
    #[inline(always)]
    pub fn is_emitter(&self, si: &SurfaceInteraction) -> bool {
        self.shapes[si.shape as usize].emitter.is_some()
    }

    /// Radiance leaving an area emitter at `si` toward `wo` (world, away from the surface).
    #[inline]
    pub fn emitted(&self, si: &SurfaceInteraction, wo: Vec3) -> Vec3 {
        let Some(e) = self.shapes[si.shape as usize].emitter else { return Vec3::ZERO };
        match &self.emitters[e as usize] {
            Emitter::Area { radiance, .. } if si.frame.n.dot(wo) > 0.0 => radiance.eval(si.uv),
            _ => Vec3::ZERO,
        }
    }

    /// Radiance arriving along an escaping ray of direction `d` (world).
    pub fn environment(&self, d: Vec3) -> Vec3 {
        let d = d.normalize();
        self.infinite.iter().map(|&e| self.eval_infinite(e as usize, d)).sum()
    }

    fn eval_infinite(&self, e: usize, d: Vec3) -> Vec3 {
        match &self.emitters[e] {
            Emitter::Constant { radiance } => *radiance,
            Emitter::EnvMap { image, scale, world_from_local } => {
                let local = world_from_local.transpose() * d;
                envmap_eval(image, envmap_uv(local)) * *scale
            }
            _ => Vec3::ZERO,
        }
    }

    fn pick_prob(&self) -> f32 {
        1.0 / self.emitters.len() as f32
    }

    /// Samples an emitter (uniformly) and a direction toward it from point `p`.
    pub fn sample_emitter(&self, p: Vec3, u1: f32, u2: Vec2) -> Option<EmitterSample> {
        if self.emitters.is_empty() {
            return None;
        }
        let n = self.emitters.len();
        let e = ((u1 * n as f32) as usize).min(n - 1);
        let pick = self.pick_prob();
        let s = match &self.emitters[e] {
            Emitter::Point { position, intensity } => {
                let v = *position - p;
                let d2 = v.length_squared();
                let dist = d2.sqrt();
                EmitterSample { wi: v / dist, dist, pdf: 1.0, weight: *intensity / d2, delta: true }
            }
            Emitter::Directional { direction, irradiance } => EmitterSample {
                wi: -*direction,
                dist: f32::INFINITY,
                pdf: 1.0,
                weight: *irradiance,
                delta: true,
            },
            Emitter::Constant { radiance } => {
                let wi = sample_uniform_sphere(u2);
                let pdf = 0.25 * std::f32::consts::FRAC_1_PI;
                EmitterSample { wi, dist: f32::INFINITY, pdf, weight: *radiance / pdf, delta: false }
            }
            Emitter::EnvMap { image, scale, world_from_local } => {
                let sampler = self.env_samplers[e].as_ref()?;
                let (uv, pdf_uv) = sampler.sample(u2);
                let sin_theta = (uv.y * std::f32::consts::PI).sin();
                if sin_theta <= 0.0 || pdf_uv <= 0.0 {
                    return None;
                }
                let pdf = pdf_uv / (2.0 * std::f32::consts::PI * std::f32::consts::PI * sin_theta);
                let wi = *world_from_local * envmap_dir(uv);
                let l = envmap_eval(image, uv) * *scale;
                EmitterSample { wi, dist: f32::INFINITY, pdf, weight: l / pdf, delta: false }
            }
            Emitter::Area { .. } if let Some(Some(light)) = self.mesh_lights.get(e) => light.sample(p, u2)?,
            Emitter::Area { shape, radiance } => {
                let (q, nq, uv, pdf_area) = self.sample_shape_point(*shape as usize, u2)?;
                let v = q - p;
                let d2 = v.length_squared();
                let dist = d2.sqrt();
                let wi = v / dist;
                let cos = -nq.dot(wi);
                if cos <= 0.0 || d2 == 0.0 {
                    return None;
                }
                let pdf = d2 * pdf_area / cos;
                let l = radiance.eval(uv);
                EmitterSample { wi, dist, pdf, weight: l / pdf, delta: false }
            }
        };
        finish_emitter_sample(s, pick)
    }

    /// The scene's one emitter, when it is a [`MeshLight`] (picked with
    /// probability 1): the case the batched samplers below run lane-wise.
    #[inline(always)]
    fn only_mesh_light(&self) -> Option<&MeshLight> {
        let (Some(Some(light)), 1) = (self.mesh_lights.first(), self.emitters.len()) else {
            return None;
        };
        debug_assert_eq!(self.pick_prob(), 1.0);
        Some(light)
    }

    /// [`World::sample_emitter`] at many points: `out[i]` for `p[i]`,
    /// `u1[i]`, `u2[i]`, the same values. A scene whose only emitter is a
    /// [`MeshLight`] is sampled 8 points at a time.
    #[inline]
    pub fn sample_emitters(&self, p: &[Vec3], u1: &[f32], u2: &[Vec2], out: &mut [Option<EmitterSample>]) {
        debug_assert!(p.len() == u1.len() && p.len() == u2.len() && p.len() == out.len());
        let Some(light) = self.only_mesh_light() else {
            for i in 0..p.len() {
                out[i] = self.sample_emitter(p[i], u1[i], u2[i]);
            }
            return;
        };
        let (mut pc, mut uc) = ([Vec3::ZERO; 8], [Vec2::ZERO; 8]);
        for (k, o) in out.chunks_mut(8).enumerate() {
            let n = o.len();
            // Full batches are read in place; the last one is padded
            // (a variable-length copy is a `memcpy` call).
            let (pk, uk) = (&p[8 * k..8 * k + n], &u2[8 * k..8 * k + n]);
            let (pc, uc) = match (<&[Vec3; 8]>::try_from(pk), <&[Vec2; 8]>::try_from(uk)) {
                (Ok(pk), Ok(uk)) => (pk, uk),
                _ => {
                    pc[..n].copy_from_slice(pk);
                    uc[..n].copy_from_slice(uk);
                    (&pc, &uc)
                }
            };
            #[cfg(target_arch = "x86_64")]
            if let Some(tables) = &light.small {
                // SAFETY: `small` is only built on a CPU with AVX2.
                unsafe { sample8_avx2(light, tables, pc, uc, o) };
                continue;
            }
            light.sample8(pc, uc, o);
        }
    }

    /// [`World::sample_emitter`] at 8 points, lane-wise: lane `i < c` of
    /// `out` for point `(p[0][i], p[1][i], p[2][i])`, `u1[i]` and
    /// `(u2[0][i], u2[1][i])`, the same values; lanes past `c` may hold
    /// anything. A scene whose only emitter is a [`MeshLight`] is sampled
    /// in 8-lane registers or loops and the samples are stored as lanes,
    /// with neither input nor output transposed (for the constant diffuse
    /// blocks of the integrator); other scenes one point at a time.
    #[inline]
    pub fn sample_emitters8(
        &self,
        p: &[[f32; 8]; 3],
        u1: &[f32; 8],
        u2: &[[f32; 8]; 2],
        c: usize,
        out: &mut EmitterLanes,
    ) {
        if let Some(light) = self.only_mesh_light() {
            #[cfg(target_arch = "x86_64")]
            if let Some(tables) = &light.small {
                // SAFETY: `small` is only built on a CPU with AVX2.
                unsafe { sample8_avx2_lanes(light, tables, p, u2, out) };
                return;
            }
            light.sample8_lanes(p, u2, out);
            return;
        }
        for i in 0..c.min(8) {
            let q = Vec3::new(p[0][i], p[1][i], p[2][i]);
            out.set(i, self.sample_emitter(q, u1[i], Vec2::new(u2[0][i], u2[1][i])));
        }
    }

    /// Solid-angle pdf with which [`World::sample_emitter`] produces the
    /// direction from `p` to the area-emitter point `si`.
    pub fn pdf_emitter_area(&self, p: Vec3, si: &SurfaceInteraction) -> f32 {
        let shape = &self.shapes[si.shape as usize];
        if shape.emitter.is_none() {
            return 0.0;
        }
        let v = si.p - p;
        let d2 = v.length_squared();
        let cos = si.ng.dot(v).abs() / d2.sqrt();
        if cos <= 0.0 {
            return 0.0;
        }
        let pdf_area = match &shape.geometry {
            WorldGeometry::Patches { patches, piece_patch, emitter_cells: Some(cells), .. } => {
                let k = piece_patch[(si.hit.prim - shape.first_prim) as usize] as usize;
                pdf_patch_area(cells, &patches[k], k, si.hit.uv.as_dvec2())
            }
            WorldGeometry::Patches { .. } => 0.0,
            _ => 1.0 / shape.area,
        };
        self.pick_prob() * d2 * pdf_area / cos
    }

    /// Solid-angle pdf of sampling escaping direction `d` from the
    /// infinite emitters, and the radiance they give along it.
    pub fn pdf_environment(&self, d: Vec3) -> f32 {
        let d = d.normalize();
        self.infinite
            .iter()
            .map(|&e| match &self.emitters[e as usize] {
                Emitter::Constant { .. } => 0.25 * std::f32::consts::FRAC_1_PI,
                Emitter::EnvMap { world_from_local, .. } => {
                    let uv = envmap_uv(world_from_local.transpose() * d);
                    let sin_theta = (uv.y * std::f32::consts::PI).sin();
                    match &self.env_samplers[e as usize] {
                        Some(s) if sin_theta > 0.0 => {
                            s.pdf(uv) / (2.0 * std::f32::consts::PI * std::f32::consts::PI * sin_theta)
                        }
                        _ => 0.0,
                    }
                }
                _ => 0.0,
            })
            .sum::<f32>()
            * self.pick_prob()
    }

    /// A point on shape `s`: position, the emitting-side normal, uv and the
    /// pdf by area. Uniform by area (pdf 1/area) on meshes and spheres; on
    /// clipped patches a cell by area, then (u, v) uniform in it, on the
    /// exact surface (pdf from [`pdf_patch_area`]).
    fn sample_shape_point(&self, s: usize, u: Vec2) -> Option<(Vec3, Vec3, Vec2, f32)> {
        let shape = &self.shapes[s];
        let flip = if shape.flip_normals { -1.0 } else { 1.0 };
        match &shape.geometry {
            WorldGeometry::Mesh {
                positions,
                normals,
                uvs,
                indices,
                face_normals,
                face_frames,
                area_distribution,
                ..
            } => {
                if indices.is_empty() {
                    return None;
                }
                let (t, ux) = area_distribution.sample(u.x);
                let su = ux.sqrt();
                let (b1, b2) = (1.0 - su, u.y * su);
                let b0 = 1.0 - b1 - b2;
                let [i0, i1, i2] = indices[t];
                let (i0, i1, i2) = (i0 as usize, i1 as usize, i2 as usize);
                let (p0, p1, p2) = (positions[i0], positions[i1], positions[i2]);
                let q = p0 * b0 + p1 * b1 + p2 * b2;
                let ng = face_normals[t] * flip;
                let uv = if uvs.is_empty() {
                    Vec2::new(b1, b2)
                } else {
                    uvs[i0] * b0 + uvs[i1] * b1 + uvs[i2] * b2
                };
                // The emitting side follows the shading normal (as `emitted`).
                let ns = if normals.is_empty() {
                    ng
                } else if let Some(f) = face_frames.get(t) {
                    f.n * flip
                } else {
                    (normals[i0] * b0 + normals[i1] * b1 + normals[i2] * b2).normalize_or_zero() * flip
                };
                let n = if ns.dot(ng) < 0.0 { -ng } else { ng };
                Some((q, n, uv, 1.0 / shape.area))
            }
            WorldGeometry::Patches { patches, domains, emitter_cells, .. } => {
                const G: usize = EMITTER_CELLS;
                let cells = emitter_cells.as_ref()?;
                let (c, ux) = cells.sample(u.x);
                let (k, j, i) = (c / (G * G), (c / G) % G, c % G);
                let st = DVec2::new((i as f64 + ux as f64) / G as f64, (j as f64 + u.y as f64) / G as f64);
                let pdf_area = pdf_patch_area(cells, &patches[k], k, st);
                if pdf_area <= 0.0 || !pdf_area.is_finite() {
                    return None;
                }
                let (q, n, _) = eval_patch_hit(&patches[k], st.as_vec2());
                let (tu, tv) = domains[k].map(st.x, st.y);
                Some((q.as_vec3(), n.as_vec3() * flip, Vec2::new(tu as f32, tv as f32), pdf_area))
            }
            WorldGeometry::NativeSubdiv { .. } => None,
            WorldGeometry::Sphere { center, radius, .. } => {
                let d = sample_uniform_sphere(u);
                let q = *center + d * *radius;
                let phi = d.y.atan2(d.x).rem_euclid(2.0 * std::f32::consts::PI);
                Some((
                    q,
                    d * flip,
                    Vec2::new(
                        phi / (2.0 * std::f32::consts::PI),
                        d.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI,
                    ),
                    1.0 / shape.area,
                ))
            }
        }
    }
}

/// An emitter sample with the choice of its emitter (probability `pick`)
/// folded in, or `None` if it carries nothing finite.
#[inline]
fn finish_emitter_sample(s: EmitterSample, pick: f32) -> Option<EmitterSample> {
    if s.pdf.is_nan() || s.pdf <= 0.0 || !s.weight.is_finite() {
        return None;
    }
    Some(EmitterSample { pdf: s.pdf * pick, weight: s.weight / pick, ..s })
}

/// Uniform direction on the unit sphere.
pub fn sample_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Mat4;
    use crate::render::integrator::spawn_ray;
    use crate::render::sampler::Sampler;
    use crate::render::texture::Texture;
    use crate::tessellate::patch::ScreenCamera;

    /// The exact unit sphere as 8 biquadratic rational patches, outward
    /// normals: `scenes/nurbs_sphere.obj` (Piegl & Tiller §7.5: the 9-point
    /// circle swept by a semicircle) through the OBJ free-form reader and
    /// Bézier extraction. The tests' ground truth is the analytic sphere.
    fn unit_sphere_patches() -> Vec<BezierPatch> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/nurbs_sphere.obj");
        let surfaces = crate::scene::obj_freeform::read_obj_freeform(&path).expect("scenes/nurbs_sphere.obj");
        let (patches, _) = crate::scene::obj_freeform::freeform_patches(&surfaces);
        assert_eq!(patches.len(), 8);
        patches
    }

    /// A world with one clipped shape.
    fn patch_world(patches: &[BezierPatch], world_from_object: Mat4) -> World {
        let (mut prims, mut pieces) = (Vec::new(), Vec::new());
        let domains = vec![ParamRect::UNIT; patches.len()];
        let (geometry, area) = clip_geometry(patches, &domains, world_from_object, &mut prims, &mut pieces);
        let shape = WorldShape {
            geometry,
            bsdf: 0,
            emitter: None,
            flip_normals: false,
            first_prim: 0,
            area,
            reads_uv: true,
        };
        let accel = Accel::build_with_patches(&prims, pieces.into(), Default::default()).unwrap();
        World {
            shapes: vec![shape],
            bsdfs: Vec::new(),
            emitters: Vec::new(),
            env_samplers: Vec::new(),
            mesh_lights: Vec::new(),
            infinite: Vec::new(),
            num_primitives: prims.len(),
            accel,
            scene_radius: 10.0,
            prim_shape: prim_shapes(&[(0, 0)], prims.len()),
        }
    }

    /// Next-event estimation on a clipped emitter (issue 6): an emissive
    /// exact sphere of radius r seen from distance D. Analytic answers: the
    /// samples' mean of 1/pdf is the solid angle of the visible cap,
    /// 2π(1 − √(1 − (r/D)²)), and the irradiance at a point facing the
    /// centre is π L (r/D)² (furnace-style: no approximation in either).
    /// Every sample's pdf equals what `pdf_emitter_area` gives the same point
    /// when a ray hits it (what MIS relies on).
    #[test]
    fn clipped_emitter_is_sampled_by_area_with_a_consistent_pdf() {
        let (c, r, d) = (Vec3::new(0.3, -0.2, 1.0), 1.25f32, 4.0f32);
        let mut world =
            patch_world(&unit_sphere_patches(), Mat4::from_translation(c) * Mat4::from_scale(Vec3::splat(r)));
        let radiance = 2.5;
        world.emitters = vec![Emitter::Area { shape: 0, radiance: Texture::Constant(Vec3::splat(radiance)) }];
        world.shapes[0].emitter = Some(0);
        if let WorldGeometry::Patches { patches, emitter_cells, .. } = &mut world.shapes[0].geometry {
            *emitter_cells = Some(super::emitter_cells(patches));
        }
        let axis = Vec3::new(1.0, 2.0, -0.5).normalize();
        let p = c + d * axis;
        let n = 10_000usize * 20;
        let mut s = Sampler::new(17, 0, 0, 0);
        let (mut omega, mut omega2, mut irr, mut irr2, mut checked) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0);
        for k in 0..n {
            let (u1, u2) = (s.next_1d(), s.next_2d());
            let Some(es) = world.sample_emitter(p, u1, u2) else { continue };
            let inv = 1.0 / es.pdf as f64;
            let e = es.weight.x as f64 * es.wi.dot(-axis).max(0.0) as f64;
            omega += inv;
            omega2 += inv * inv;
            irr += e;
            irr2 += e * e;
            // The sampled point lies on the sphere, and a ray to it hits it
            // there with the same pdf.
            let q = p + es.wi * es.dist;
            assert!(((q - c).length() / r - 1.0).abs() < 1e-5, "sample off the surface: {q}");
            // Not at the poles: there the edges of the patches collapse, the
            // hit's u is ill-conditioned and so is the area element there.
            if k % 10 == 0 && ((q - c).z / r).abs() < 0.98 {
                let si = world.intersect(&Ray::new(p, es.wi, 0.0, f32::INFINITY)).expect("ray to the sample");
                // Not grazing: the pdf goes as 1/cos, and at cos → 0 the f32
                // rounding of the hit point changes cos by percents.
                if (si.t - es.dist).abs() < 1e-4 * d && si.ng.dot(-es.wi) > 0.05 {
                    let pdf = world.pdf_emitter_area(p, &si);
                    assert!((pdf / es.pdf - 1.0).abs() < 1e-3, "pdf {pdf} vs sampled {} at {q}", es.pdf);
                    checked += 1;
                }
            }
        }
        let mean_sd = |sum: f64, sum2: f64| {
            let m = sum / n as f64;
            (m, ((sum2 / n as f64 - m * m) / n as f64).sqrt())
        };
        let ratio = (r / d) as f64;
        let cap = 2.0 * std::f64::consts::PI * (1.0 - (1.0 - ratio * ratio).sqrt());
        let (om, om_sd) = mean_sd(omega, omega2);
        let (e, e_sd) = mean_sd(irr, irr2);
        let e_exact = std::f64::consts::PI * radiance as f64 * ratio * ratio;
        eprintln!(
            "solid angle {om} ± {om_sd} vs {cap}; irradiance {e} ± {e_sd} vs {e_exact}; {checked} pdfs checked"
        );
        assert!((om - cap).abs() < 4.0 * om_sd && om_sd < 0.01 * cap, "solid angle {om} ± {om_sd} vs {cap}");
        assert!(
            (e - e_exact).abs() < 4.0 * e_sd && e_sd < 0.01 * e_exact,
            "irradiance {e} ± {e_sd} vs {e_exact}"
        );
        assert!(checked > n / 50, "{checked}");
    }

    /// The 8-lane emitter sampling ([`MeshLight::sample8_avx2`] for lights
    /// of at most 8 triangles, [`MeshLight::sample8`] otherwise) gives the
    /// bits of [`World::sample_emitter`] at every point: random and edge
    /// random numbers (0, the cdf's bin edges, 1 − ε), points behind the
    /// light (`None`), flipped normals, partial batches.
    #[test]
    fn emitter_batches_match_the_one_point_path() {
        let lights = [
            "<shape type=\"rectangle\">",
            "<shape type=\"rectangle\"><boolean name=\"flip_normals\" value=\"true\"/>",
            "<shape type=\"cube\">",
        ];
        for (k, light) in lights.iter().enumerate() {
            let xml = format!(
                "<scene version=\"3.0.0\">{light}<transform name=\"to_world\"><scale x=\"0.3\" y=\"0.7\" z=\"0.5\"/>\
                 <rotate x=\"1\" angle=\"70\"/><translate y=\"1.5\"/></transform>\
                 <emitter type=\"area\"><rgb name=\"radiance\" value=\"17, 12, 4\"/></emitter></shape>\
                 <shape type=\"sphere\"><float name=\"radius\" value=\"0.2\"/></shape></scene>"
            );
            let scene =
                crate::scene::parse_scene(&xml, std::path::Path::new("test.xml"), &[]).expect("scene");
            let world = World::build(&scene);
            let light = world.mesh_lights[0].as_ref().expect("a mesh light");
            #[cfg(target_arch = "x86_64")]
            assert_eq!(
                light.small.is_some(),
                k < 2 && crate::accel::traverse::has_avx2(),
                "light {k}: the AVX2 path for <= 8 triangles"
            );
            let mut edges: Vec<f32> = light.area_distribution.cdf().to_vec();
            edges.extend([0.0, 1.0 - f32::EPSILON, 0.5f32.next_down(), 0.5f32.next_up()]);
            edges.retain(|&u| u < 1.0);
            let mut smp = Sampler::new(5, k as u32, 0, 0);
            let n = 8 * 400 + 5;
            let (mut p, mut u1, mut u2) = (Vec::new(), Vec::new(), Vec::new());
            for i in 0..n {
                // Points around the light, some behind it or in its plane.
                let q = Vec3::new(2.0 * smp.next_1d() - 1.0, 3.0 * smp.next_1d(), 2.0 * smp.next_1d() - 1.0);
                p.push(if i % 50 == 7 { Vec3::new(0.0, 1.5, 0.0) } else { q });
                u1.push(smp.next_1d());
                let e = |j: usize| edges[j % edges.len()];
                u2.push(if i % 3 == 0 { Vec2::new(e(i / 3), smp.next_1d()) } else { smp.next_2d() });
            }
            let mut out = vec![None; n];
            world.sample_emitters(&p, &u1, &u2, &mut out);
            let bits = |s: &Option<EmitterSample>| {
                s.map(|s| {
                    let f = [s.wi.to_array(), [s.dist, s.pdf, 0.0], s.weight.to_array()].concat();
                    (f.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), s.delta)
                })
            };
            let mut none = 0;
            for i in 0..n {
                let one = world.sample_emitter(p[i], u1[i], u2[i]);
                assert_eq!(bits(&out[i]), bits(&one), "light {k}, point {i}: {:?} vs {:?}", out[i], one);
                none += one.is_none() as usize;
            }
            assert!(none > 0 && none < n * 3 / 4, "light {k}: {none} of {n} samples are None");
            // The lane-wise forms: `sample_emitters8` (AVX2 registers for
            // the rectangles here, the portable loops for the cube) and the
            // portable loops for every light; the last block is partial.
            for b in 0..n.div_ceil(8) {
                let c = (n - 8 * b).min(8);
                let (mut pl, mut u1l, mut u2l) = ([[0.0f32; 8]; 3], [0.0f32; 8], [[0.0f32; 8]; 2]);
                for i in 0..c {
                    let q = p[8 * b + i];
                    for a in 0..3 {
                        pl[a][i] = q[a];
                    }
                    u1l[i] = u1[8 * b + i];
                    u2l[0][i] = u2[8 * b + i].x;
                    u2l[1][i] = u2[8 * b + i].y;
                }
                let mut lanes = EmitterLanes::default();
                world.sample_emitters8(&pl, &u1l, &u2l, c, &mut lanes);
                let mut portable = EmitterLanes::default();
                light.sample8_lanes(&pl, &u2l, &mut portable);
                for i in 0..c {
                    let one = bits(&out[8 * b + i]);
                    assert_eq!(bits(&lanes.get(i)), one, "light {k}, point {}: lanes", 8 * b + i);
                    assert_eq!(bits(&portable.get(i)), one, "light {k}, point {}: portable lanes", 8 * b + i);
                }
            }
        }
    }

    /// [`World::sample_emitters8`] in a scene with several emitters (each
    /// lane one point at a time) gives the bits of
    /// [`World::sample_emitter`], delta emitters included, for every count
    /// of lanes.
    #[test]
    fn emitter_lanes_match_the_one_point_path_with_several_emitters() {
        let xml = "<scene version=\"3.0.0\"><shape type=\"rectangle\"><transform name=\"to_world\">\
                   <rotate x=\"1\" angle=\"90\"/><translate y=\"1.5\"/></transform>\
                   <emitter type=\"area\"><rgb name=\"radiance\" value=\"5, 4, 3\"/></emitter></shape>\
                   <emitter type=\"point\"><point name=\"position\" x=\"0.3\" y=\"1\" z=\"0\"/>\
                   <rgb name=\"intensity\" value=\"2, 2, 2\"/></emitter>\
                   <emitter type=\"constant\"><rgb name=\"radiance\" value=\"0.5, 0.5, 0.5\"/></emitter>\
                   <shape type=\"sphere\"><float name=\"radius\" value=\"0.2\"/></shape></scene>";
        let scene = crate::scene::parse_scene(xml, std::path::Path::new("test.xml"), &[]).expect("scene");
        let world = World::build(&scene);
        assert_eq!(world.emitters.len(), 3);
        let bits = |s: &Option<EmitterSample>| {
            s.map(|s| {
                let f = [s.wi.to_array(), [s.dist, s.pdf, 0.0], s.weight.to_array()].concat();
                (f.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), s.delta)
            })
        };
        let mut smp = Sampler::new(9, 1, 2, 3);
        let (mut some, mut delta) = (0, 0);
        for c in (1..=8).cycle().take(400) {
            let (mut p, mut u1, mut u2) = ([[0.0f32; 8]; 3], [0.0f32; 8], [[0.0f32; 8]; 2]);
            for i in 0..8 {
                for row in &mut p {
                    row[i] = 2.0 * smp.next_1d() - 1.0;
                }
                u1[i] = smp.next_1d();
                u2[0][i] = smp.next_1d();
                u2[1][i] = smp.next_1d();
            }
            let mut lanes = EmitterLanes::default();
            world.sample_emitters8(&p, &u1, &u2, c, &mut lanes);
            for i in 0..c {
                let q = Vec3::new(p[0][i], p[1][i], p[2][i]);
                let one = world.sample_emitter(q, u1[i], Vec2::new(u2[0][i], u2[1][i]));
                assert_eq!(bits(&lanes.get(i)), bits(&one), "{c} lanes, lane {i}");
                some += one.is_some() as usize;
                delta += one.is_some_and(|s| s.delta) as usize;
            }
        }
        assert!(some > 0 && delta > 0 && delta < some, "{some} samples, {delta} delta");
    }

    /// The per-primitive shape table gives what the binary search over
    /// the shapes' starts gives, including around empty shapes.
    #[test]
    fn shape_table_matches_the_binary_search() {
        let order = [(0, 0), (3, 1), (3, 2), (5, 3), (9, 4), (9, 5)];
        let table = prim_shapes(&order, 12);
        for prim in 0..12u32 {
            let k = order.partition_point(|&(p, _)| p <= prim) - 1;
            assert_eq!(table[prim as usize], order[k].1, "prim {prim}");
        }
    }

    #[test]
    fn small_patches_on_screen_are_not_pre_split() {
        let patch = &unit_sphere_patches()[0];
        let camera = |z: f64| ScreenCamera {
            position: DVec3::new(0.0, 0.0, z),
            tan_half_fov_x: 0.5,
            image_width: 512,
            world_from_object: crate::math::DMat4::IDENTITY,
        };
        // Hull diagonal √3 ≈ 1.73: at distance 1000, 512 / (2·0.5·1000) px
        // per unit → 0.9 px; at distance 3, ~300 px.
        let (far, near) = (camera(1001.0), camera(4.0));
        assert_eq!(screen_flatness(&far)(patch), 1.0);
        assert_eq!(screen_flatness(&near)(patch), DEFAULT_FLATNESS);
        assert_eq!(prepare_patch(patch, 1.0).len(), 1);
        assert!(prepare_patch(patch, DEFAULT_FLATNESS).len() > 1);
    }

    #[test]
    fn clipped_sphere_interaction_is_exact() {
        let (c, r) = (Vec3::new(0.5, -1.0, 2.0), 1.5);
        let world =
            patch_world(&unit_sphere_patches(), Mat4::from_translation(c) * Mat4::from_scale(Vec3::splat(r)));
        // Area by quadrature vs 4 pi r^2.
        let area = world.shapes[0].area as f64;
        let exact = 4.0 * std::f64::consts::PI * (r as f64).powi(2);
        assert!((area - exact).abs() < 1e-5 * exact, "{area} vs {exact}");
        let mut s = Sampler::new(3, 0, 0, 0);
        let mut hits = 0;
        for _ in 0..20_000 {
            let o = c + 4.0 * sample_uniform_sphere(s.next_2d());
            let target = c + 1.2 * r * (s.next_2d().x - 0.5) * sample_uniform_sphere(s.next_2d());
            let Some(si) = world.intersect(&Ray::new(o, target - o, 0.0, f32::INFINITY)) else { continue };
            hits += 1;
            let radial = (si.p - c) / r;
            assert!((radial.length() - 1.0).abs() < 1e-5, "point off the sphere: {:?}", si.p);
            assert!(si.ng.dot(radial.normalize()) > 1.0 - 1e-5, "normal {:?} at {:?}", si.ng, si.p);
            assert!((si.frame.n - si.ng).length() < 1e-6);
        }
        assert!(hits > 5000, "{hits}");
    }

    /// Self-intersection: a secondary ray spawned from a clipped hit (the
    /// integrator's `spawn_ray`, offset along the exact normal) never
    /// re-hits the surface at t ≈ 0. On the sphere, outgoing rays escape
    /// and incoming rays hit the far side at the analytic chord length.
    #[test]
    fn secondary_rays_leave_clipped_surfaces() {
        let (c, r) = (Vec3::new(0.0, 0.0, 0.0), 2.0);
        let world =
            patch_world(&unit_sphere_patches(), Mat4::from_translation(c) * Mat4::from_scale(Vec3::splat(r)));
        let mut s = Sampler::new(9, 0, 0, 0);
        let (mut out, mut inward, mut shadow) = (0, 0, 0);
        for k in 0..20_000 {
            let o = c + 5.0 * sample_uniform_sphere(s.next_2d());
            let target = c + 0.99 * r * sample_uniform_sphere(s.next_2d());
            let Some(si) = world.intersect(&Ray::new(o, target - o, 0.0, f32::INFINITY)) else { continue };
            let d = sample_uniform_sphere(s.next_2d());
            let ray = spawn_ray(&si, d, f32::INFINITY);
            let cos = d.dot(si.ng);
            let next = world.accel.intersect(&ray);
            if cos > 0.0 {
                assert!(next.is_none(), "ray {k} re-hit at t = {:?} (cos {cos})", next.map(|h| h.t));
                out += 1;
            } else {
                // The exit point from the (offset, inside) origin: the
                // positive root of |o + t d - c|² = r².
                let (o, dd) = ((ray.o - c).as_dvec3(), ray.d.as_dvec3());
                let (b, cc) = (o.dot(dd), o.length_squared() - (r as f64).powi(2));
                assert!(cc < 0.0, "ray {k}: offset origin outside the sphere");
                let chord = -b + (b * b - cc).sqrt();
                let h = next.unwrap_or_else(|| panic!("ray {k} leaked out of the sphere (cos {cos})"));
                assert!((h.t as f64 - chord).abs() < 1e-5 * r as f64, "ray {k}: t {} vs chord {chord}", h.t);
                inward += 1;
            }
            // A shadow ray towards a point outside, as next-event estimation
            // spawns it, is not occluded by the surface it leaves.
            let light = si.p + si.ng * 3.0 + 0.5 * sample_uniform_sphere(s.next_2d());
            let to = light - si.p;
            if to.dot(si.ng) > 0.0 {
                let dist = to.length();
                // Skip lights below the tangent plane of a far point on the sphere.
                let ray = spawn_ray(&si, to / dist, dist);
                assert!(!world.accel.occluded(&ray), "ray {k}: shadow ray blocked by its own surface");
                shadow += 1;
            }
        }
        assert!(out > 3000 && inward > 3000 && shadow > 3000, "{out} {inward} {shadow}");
    }
}
