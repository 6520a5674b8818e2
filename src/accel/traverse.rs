//! Our own traversal kernel over an obvhs-built BVH: obvhs builds a BVH2
//! (PLOC + reinsertion, one primitive per leaf); we collapse it into 8-wide
//! nodes and leaves by an SAH-optimal dynamic program (Ylitie et al. 2017),
//! with exact f32 child boxes in SoA layout and trace them with an 8-lane
//! slab test (AVX2 when the CPU has it, portable code otherwise), ordered
//! front-to-back traversal with a stack of (distance, node) keys, and leaf
//! blocks of four triangles tested at once with the watertight test. Packets
//! of 16 rays share one interval node test; on AVX-512 a leaf that several
//! of their rays enter is tested 16 rays per triangle. Equal distances go to
//! the smaller primitive index, so every path returns the same hit.
//!
//! References: Wald et al., "Embree: a kernel framework for efficient CPU ray
//! tracing", TOG 2014 (wide BVH, SoA nodes, distance-sorted stack); Ize,
//! "Robust BVH Ray Traversal", JCGT 2(2), 2013 (the conservative slab test:
//! `(b - o) * (1/d)` with the far distance scaled by `1 + 2γ₃`); Woop, Benthin
//! & Wald 2013 (the watertight triangle test, here four lanes at a time with
//! the same operations in the same order as [`intersect_triangle`], so hits
//! are bit-identical to the scalar test).
//!
//! Triangles go into SIMD blocks; every other primitive kind (spheres,
//! patch pieces) goes through [`Primitive::intersect`] in "mixed" leaves, so
//! a new kind is one arm there.

use std::mem::MaybeUninit;

use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::ploc::PlocSearchDistance;

use std::sync::Arc;

use super::{Hit, PatchStore, Primitive, patch_store_bytes};
use crate::intersect::triangle::{RayShear, intersect_triangle, permutation};
use crate::math::{Ray, Vec2, Vec3, Vec3A};

/// Node children: the top bit marks a leaf.
const LEAF: u32 = 1 << 31;
/// A leaf with non-triangle primitives (or too many blocks): the low 30 bits
/// index [`WideBvh::mixed`].
const MIXED: u32 = 1 << 30;
/// A triangle-only leaf: `LEAF | (blocks - 1) << TRI_COUNT_SHIFT | first block`.
const TRI_COUNT_SHIFT: u32 = 26;
const TRI_START_MASK: u32 = (1 << TRI_COUNT_SHIFT) - 1;
const MAX_TRI_BLOCKS: usize = 16;

/// Fixed traversal stack; deeper trees fall back to a heap stack.
const STACK_SIZE: usize = 256;

/// Ize 2013: scaling the far slab distance by `1 + 2γ₃` (γₙ = nε/(1-nε),
/// ε = 2⁻²⁴) makes the float slab test conservative.
const ROBUST_FAR: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// An 8-wide node: child boxes as `[min_x, max_x, min_y, max_y, min_z, max_z]`
/// rows of 8 lanes; empty lanes have an inverted box that no ray hits.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node8 {
    bounds: [[f32; 8]; 6],
    child: [u32; 8],
    /// Bit `i`: child `i` is a triangle-only leaf (for the prefetch; it
    /// lives in the padding to the 64-byte alignment).
    tri_leaves: u32,
    /// Bit `i`: child `i` has a box (`min <= max` on every axis), for the
    /// AVX2 node test's min/max slab form, which would let the inverted
    /// boxes of empty lanes through.
    /// Set by [`Node8::live_mask`] once the bounds are final.
    live: u32,
}

impl Node8 {
    /// The children with a box, `min <= max` on every axis (bit `i`: child
    /// `i`), as [`Node8::live`] holds it.
    fn live_mask(&self) -> u32 {
        let b = &self.bounds;
        (0..8).fold(0, |m, i| m | ((0..3).all(|a| b[2 * a][i] <= b[2 * a + 1][i]) as u32) << i)
    }
}

const EMPTY_NODE: Node8 = Node8 {
    bounds: [
        [f32::INFINITY; 8],
        [f32::NEG_INFINITY; 8],
        [f32::INFINITY; 8],
        [f32::NEG_INFINITY; 8],
        [f32::INFINITY; 8],
        [f32::NEG_INFINITY; 8],
    ],
    child: [0; 8],
    tri_leaves: 0,
    live: 0,
};

/// Four triangles in SoA: `p[vertex][axis][lane]`. Unused lanes hold NaN
/// vertices, which the test rejects. 160 bytes aligned to 32, so that every
/// block lies in exactly three cache lines (aligned to 16, half of them
/// straddled four) and [`WideBvh::prefetch_leaves`] needs three prefetches.
/// With `tmax_incl` kept per ray (`leaf_closest_lim`): 4 interleaved rounds
/// vs f20727e (`LOFT_BENCH_CPU=3`), ours/E1 camera A/B/C/T 0.81/0.81/0.90/
/// 0.92 -> 0.87/0.89/1.01/1.04, bounce 0.75/0.79/0.80/0.86 -> 0.81/0.86/
/// 0.87/0.94, shadow unchanged within noise (5 more rounds of A, B shadow).
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct Tri4 {
    p: [[[f32; 4]; 3]; 3],
    /// Caller-order primitive index per lane.
    ids: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<Tri4>() == 160);

impl Tri4 {
    fn vertices(&self, lane: usize) -> [Vec3; 3] {
        let v = |k: usize| Vec3::new(self.p[k][0][lane], self.p[k][1][lane], self.p[k][2][lane]);
        [v(0), v(1), v(2)]
    }
}

/// A leaf holding other primitives as well (or many triangle blocks).
#[derive(Clone, Copy, Debug)]
struct MixedLeaf {
    tri_start: u32,
    tri_count: u32,
    other_start: u32,
    other_count: u32,
}

/// A wide BVH's size and SAH cost in Embree's terms (its `verbose=2` build
/// report). The SAH sums are the surface area of every inner node, and of
/// every leaf times its blocks, over the root's: the expected node and
/// block tests of a ray through the root without ordering or culling.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, Default)]
pub struct TreeStats {
    /// Inner (8-wide) nodes.
    pub nodes: usize,
    pub leaves: usize,
    /// 4-triangle blocks over all leaves.
    pub blocks: usize,
    pub children_per_node: f64,
    pub sah_inner: f64,
    pub sah_leaf: f64,
}

/// The wide BVH and its leaf data.
pub struct WideBvh {
    nodes: HugeBuf<Node8>,
    tris: HugeBuf<Tri4>,
    mixed: Vec<MixedLeaf>,
    /// Non-triangle primitives and their caller-order indices.
    others: Vec<(Primitive, u32)>,
    /// What [`Primitive::Patch`] entries of `others` index.
    patches: PatchStore,
    /// Entries the traversal stack needs at most (7 per level).
    stack_need: usize,
    avx2: bool,
    /// AVX-512F as well: packet leaves test up to 16 rays per triangle.
    avx512: bool,
}

/// A fixed-capacity buffer of plain data, read as a slice (the wide BVH's
/// nodes and leaf blocks). Buffers of 2 MiB and more are 2 MiB-aligned and
/// advised for transparent huge pages (`madvise(MADV_HUGEPAGE)` before the
/// first write; the tail after the last whole huge page stays on normal
/// pages), so that the traversal's scattered reads miss the TLB less. THP
/// is `madvise` on the bench host, and Embree's buffers got no huge pages
/// there. Against `Vec`s, accel bench (`LOFT_BENCH_CPU=5`), interleaved
/// runs, median ours/E1: A (about 68 MB of nodes and blocks) bounce 0.84
/// -> 0.87 (4 runs, each pair up; 0.83 -> 0.86 over 19 earlier ones, 15
/// up and 3 down), camera 0.89 -> 0.90 (0.88 -> 0.90), shadow 0.82 -> 0.82
/// (0.82 -> 0.83, 11 up and 8 down); B and T (one or two whole huge
/// pages) within noise. Build time unchanged.
struct HugeBuf<T: Copy> {
    ptr: std::ptr::NonNull<T>,
    len: usize,
    cap: usize,
}

// SAFETY: `HugeBuf` owns its elements as a `Vec<T>` does.
unsafe impl<T: Copy + Send> Send for HugeBuf<T> {}
// SAFETY: as above; `&HugeBuf` only gives out `&[T]`.
unsafe impl<T: Copy + Sync> Sync for HugeBuf<T> {}

const HUGE_PAGE: usize = 2 << 20;

impl<T: Copy> HugeBuf<T> {
    fn layout(cap: usize) -> std::alloc::Layout {
        let bytes = cap.checked_mul(std::mem::size_of::<T>()).expect("buffer size");
        let align = if bytes >= HUGE_PAGE { HUGE_PAGE } else { std::mem::align_of::<T>() };
        std::alloc::Layout::from_size_align(bytes, align).expect("buffer size")
    }

    fn with_capacity(cap: usize) -> HugeBuf<T> {
        let layout = Self::layout(cap);
        if layout.size() == 0 {
            return HugeBuf { ptr: std::ptr::NonNull::dangling(), len: 0, cap };
        }
        // SAFETY: the layout has a nonzero size.
        let p = unsafe { std::alloc::alloc(layout) } as *mut T;
        let Some(ptr) = std::ptr::NonNull::new(p) else { std::alloc::handle_alloc_error(layout) };
        #[cfg(target_os = "linux")]
        if layout.size() >= HUGE_PAGE {
            let whole = layout.size() / HUGE_PAGE * HUGE_PAGE;
            // SAFETY: `[p, p + whole)` lies in the allocation; the advice
            // changes only how its pages are mapped, never their contents (a
            // failure leaves normal pages).
            unsafe { libc::madvise(p as *mut libc::c_void, whole, libc::MADV_HUGEPAGE) };
        }
        HugeBuf { ptr, len: 0, cap }
    }

    fn from_slice(v: &[T]) -> HugeBuf<T> {
        let mut b = Self::with_capacity(v.len());
        for &x in v {
            b.push(x);
        }
        b
    }

    #[inline]
    fn push(&mut self, x: T) {
        assert!(self.len < self.cap, "HugeBuf is full");
        // SAFETY: `len < cap`: inside the allocation.
        unsafe { self.ptr.as_ptr().add(self.len).write(x) };
        self.len += 1;
    }

    fn capacity(&self) -> usize {
        self.cap
    }
}

impl<T: Copy> std::ops::Deref for HugeBuf<T> {
    type Target = [T];
    #[inline(always)]
    fn deref(&self) -> &[T] {
        // SAFETY: the first `len` elements were written by `push`.
        unsafe { std::slice::from_raw_parts(self.ptr.as_ptr(), self.len) }
    }
}

impl<T: Copy> Drop for HugeBuf<T> {
    fn drop(&mut self) {
        let layout = Self::layout(self.cap);
        if layout.size() != 0 {
            // SAFETY: allocated by `with_capacity` with this layout.
            unsafe { std::alloc::dealloc(self.ptr.as_ptr() as *mut u8, layout) };
        }
    }
}

/// Pushes the traversal key `k` onto `stack[base..*sp]`, which is kept in
/// descending order (the nearest entry on top), by insertion.
///
/// # Safety
/// `*sp < stack.len()` and `stack[base..*sp]` are initialised.
#[inline(always)]
unsafe fn insert_sorted(stack: &mut [MaybeUninit<u64>], base: usize, sp: &mut usize, k: u64) {
    let mut j = *sp;
    // SAFETY: `base <= j - 1 < j <= *sp < stack.len()`; the entries read
    // lie in the initialised `base..*sp`.
    unsafe {
        while j > base && stack.get_unchecked(j - 1).assume_init() < k {
            let up = stack.get_unchecked(j - 1).assume_init();
            stack.get_unchecked_mut(j).write(up);
            j -= 1;
        }
        stack.get_unchecked_mut(j).write(k);
    }
    *sp += 1;
}

/// Per-ray data for the kernel. The watertight axes and shear are read from
/// `shear`, not kept a second time here (callgrind, Cornell box 32x32 16 spp:
/// 97.02 -> 96.90 M instructions, shadow rays -5 per ray). Measured and
/// dropped: `RayShear::new` picking `d[kx]`, `d[ky]`, `d[kz]` by selects on
/// the comparison bits instead of the store-then-indexed-load: LLVM made
/// branches, +16 instructions per closest-hit ray, 97.02 -> 98.23 M.
///
/// The origin is read from `ray` (no copies in an `o` row and in the
/// shear), and the portable node test's near rows are derived from the
/// signs of `rdir` there, not stored here (the AVX2 node test takes the
/// min/max of both planes and never used them). Callgrind: render 32x32
/// 16 spp 77.40 -> 76.34 M instructions (`closest_hybrid_avx2` 24.61 ->
/// 23.72 M); accel bench B single-ray bounce 111.80 -> 110.12 M, K
/// `ours16` bounce 27.70 -> 26.82 M.
#[derive(Clone, Copy)]
struct RayPre {
    ray: Ray,
    shear: RayShear,
    rdir: [f32; 3],
    /// `[o, -rdir, tmin, ROBUST_FAR]` ([`NodeRay::scalars`]): the closest-hit AVX2
    /// kernel's node-test operands, which it writes here and broadcasts
    /// from ([`NodeRay::loaded`]); zeros elsewhere. (Written by
    /// [`RayPre::new_avx2`] for every ray, the packets' per-ray setup
    /// included: ours16/E16 bounce -1..-3%.)
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    row: [f32; 8],
}

impl RayPre {
    #[inline(always)]
    fn new(ray: &Ray) -> RayPre {
        let shear = RayShear::new(ray);
        let d = ray.d.to_array();
        let mut rdir = [0.0; 3];
        for a in 0..3 {
            rdir[a] = finite_rcp(d[a]);
        }
        RayPre { ray: *ray, shear, rdir, row: [0.0; 8] }
    }

    /// The origin as an array (a view of `ray.o`).
    #[inline(always)]
    fn o(&self) -> &[f32; 3] {
        self.ray.o.as_ref()
    }

    /// Row of `Node8::bounds` holding the near plane on axis `a` (`2a` or
    /// `2a + 1`); the far plane's is `near ^ 1`.
    #[inline(always)]
    fn near(&self, a: usize) -> usize {
        2 * a + (self.rdir[a] < 0.0) as usize
    }

    /// [`RayPre::new`] in SSE/AVX lanes, with the same bits: the three
    /// reciprocals as one 4-lane division, the shear by
    /// [`RayShear::new_avx`].
    ///
    /// # Safety
    /// The CPU has AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    #[inline]
    unsafe fn new_avx2(ray: &Ray) -> RayPre {
        use std::arch::x86_64::*;
        // SAFETY: the caller's CPU has AVX2.
        unsafe {
            let shear = RayShear::new_avx(ray);
            let d = _mm_setr_ps(ray.d.x, ray.d.y, ray.d.z, 1.0);
            // `finite_rcp` per lane: |d| < 1e-30 becomes ±1e-30.
            let sign = _mm_set1_ps(-0.0);
            let tiny = _mm_cmplt_ps(_mm_andnot_ps(sign, d), _mm_set1_ps(1e-30));
            let d = _mm_blendv_ps(d, _mm_or_ps(_mm_and_ps(d, sign), _mm_set1_ps(1e-30)), tiny);
            let rdir4 = _mm_div_ps(_mm_set1_ps(1.0), d);
            let mut rdir = [0.0f32; 4];
            _mm_storeu_ps(rdir.as_mut_ptr(), rdir4);
            let rdir = [rdir[0], rdir[1], rdir[2]];
            RayPre { ray: *ray, shear, rdir, row: [0.0; 8] }
        }
    }
}

/// A finite reciprocal of a direction component, so that `(b - o) * rdir`
/// never forms `0 * inf`.
#[inline(always)]
fn finite_rcp(d: f32) -> f32 {
    let d = if d.abs() < 1e-30 { 1e-30f32.copysign(d) } else { d };
    1.0 / d
}

/// The closest hit found so far.
struct Best {
    t: f32,
    prim: u32,
    uv: Vec2,
}

impl Best {
    /// Whether a hit at `t` on primitive `id` replaces this one: nearer, or
    /// as near on a smaller index, so that a tie (a ray through a shared
    /// vertex or edge) does not depend on the traversal order (packets visit
    /// leaves in another order than single rays) and matches brute force.
    #[inline(always)]
    fn beaten_by(&self, t: f32, id: u32) -> bool {
        t < self.t || (t == self.t && self.prim != u32::MAX && id < self.prim)
    }

    /// The `tmax` for candidate tests (which keep `t < tmax`) that lets a
    /// tie with the current hit through; without a hit, the ray's own.
    #[inline(always)]
    fn tmax_incl(&self) -> f32 {
        if self.prim != u32::MAX { self.t.next_up() } else { self.t }
    }
}

impl WideBvh {
    /// Builds obvhs's BVH2 over the primitive boxes (current rayon pool) and
    /// collapses it into 8-wide nodes. `prims` must not contain patches.
    pub fn build(prims: &[Primitive]) -> WideBvh {
        Self::build_with_patches(prims, Arc::from([]))
    }

    /// [`WideBvh::build`] for primitives whose [`Primitive::Patch`] entries
    /// index `patches`.
    pub fn build_with_patches(prims: &[Primitive], patches: PatchStore) -> WideBvh {
        let mut w = WideBvh {
            nodes: HugeBuf::with_capacity(0),
            tris: HugeBuf::with_capacity(0),
            mixed: Vec::new(),
            others: Vec::new(),
            patches,
            stack_need: 0,
            avx2: has_avx2(),
            avx512: has_avx512(),
        };
        if prims.is_empty() {
            return w;
        }
        let boxes: Vec<obvhs::aabb::Aabb> = prims
            .iter()
            .map(|p| {
                let b = p.bounds(&w.patches);
                obvhs::aabb::Aabb::new(Vec3A::from(b.min), Vec3A::from(b.max))
            })
            .collect();
        // One primitive per BVH2 leaf: the wide collapse forms the leaves.
        // PLOC with its full search distance from the first iteration
        // (`search_depth_threshold` 0; `medium_build` uses distance 1 for
        // the first 3) and distance 6 (`Low`) instead of 14, which keeps
        // the build time. Per ray on bounce / shadow rays, B: nodes 8.01 /
        // 7.63 -> 7.88 / 7.49, blocks 2.23 / 2.43 -> 2.08 / 2.21; A: nodes
        // 9.89 / 9.76 -> 9.61 / 9.41, blocks 2.24 / 2.69 -> 2.07 / 2.42.
        // SAH B 11.99 + 3.64 -> 11.78 + 3.32 (very_slow: 11.38 + 3.28).
        // Single-ray traversal instructions (callgrind, 3 rounds) B / C:
        // camera -1.8 / -1.8%, bounce -3.3 / -2.9%, shadow -4.5 / -4.4%;
        // the renderer's Cornell box 132.7 -> 118.5 M instructions (its
        // 25 primitives were mostly paired at distance 1). A's build: 10
        // interleaved runs, median 1.15 -> 1.04 s wall (loaded machine;
        // whole-bench instructions +0.39 G of 11.6 G). Search distance 14
        // at depth 0 was slightly better per ray but doubled A's build
        // (2.05 s vs 1.2 s); `Minimum` 2 at depth 0 mixed (B nodes down,
        // blocks up); more reinsertion (0.1-0.5) bought less per build ms.
        // Again at 60abb9a, B per ray on bounce rays: reinsertion 0.3 / 1.0
        // took nodes 7.48 -> 7.51 / 7.42 and blocks 2.66 -> 2.57 / 2.55, SAH
        // 15.44 -> 15.12 / 14.96, build 61 -> 193 / 480 ms; ours/E1 bounce
        // and shadow within +-2% (one run of 3 rounds); search distance 32
        // with reinsertion 0.05 / 1.0: nodes 7.55 / 7.34, blocks 2.62 /
        // 2.59, build 130 / 531 ms, B and C -9..+7% with no consistent
        // direction (one run each). (Embree's tree, counted in its kernel
        // by callgrind on the same rays: 7.2 node tests and 2.3 blocks per
        // ray.)
        let params = BvhBuildParams {
            max_prims_per_leaf: 1,
            ploc_search_distance: PlocSearchDistance::Low,
            search_depth_threshold: 0,
            ..BvhBuildParams::medium_build()
        };
        let bvh2 = build_bvh2(&boxes, params, &mut Default::default());
        w.collapse(&bvh2, prims);
        w
    }

    /// Traversal statistics of [`WideBvh::intersect`] summed over `rays`:
    /// (inner nodes tested, leaves entered, 4-triangle blocks tested). The
    /// same front-to-back order and culling as the kernel, in plain code.
    #[doc(hidden)]
    pub fn closest_stats(&self, rays: &[Ray]) -> [u64; 3] {
        let mut c = [0u64; 3];
        if self.nodes.is_empty() {
            return c;
        }
        for ray in rays {
            let r = RayPre::new(ray);
            let mut best = Best { t: ray.tmax, prim: u32::MAX, uv: Vec2::ZERO };
            let mut lim = best.tmax_incl();
            let mut stack: Vec<(f32, u32)> = vec![(0.0, 0)];
            while let Some((tn0, cur)) = stack.pop() {
                if tn0 > best.t * ROBUST_FAR {
                    continue;
                }
                if cur & LEAF == 0 {
                    c[0] += 1;
                    let node = &self.nodes[cur as usize];
                    let mut tn = [0.0f32; 8];
                    let mut mask = test_node_portable(node, &r, best.t, &mut tn);
                    let mut kids = Vec::new();
                    while mask != 0 {
                        let i = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        kids.push((tn[i].max(0.0), node.child[i]));
                    }
                    kids.sort_by(|a, b| b.0.total_cmp(&a.0));
                    stack.extend(kids);
                } else {
                    c[1] += 1;
                    c[2] += self.leaf_ranges(cur).1 as u64;
                    self.leaf_closest_lim(cur, &r, &mut best, &mut lim);
                }
            }
        }
        c
    }

    /// Tree statistics in Embree's terms (its `verbose=2` build report).
    #[doc(hidden)]
    pub fn tree_stats(&self) -> TreeStats {
        if self.nodes.is_empty() {
            return TreeStats::default();
        }
        let half_area = |n: &Node8, i: usize| {
            let e: [f64; 3] =
                std::array::from_fn(|a| (n.bounds[2 * a + 1][i] - n.bounds[2 * a][i]).max(0.0) as f64);
            e[0] * e[1] + e[1] * e[2] + e[2] * e[0]
        };
        let root = &self.nodes[0];
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for i in 0..8 {
            for a in 0..3 {
                if root.bounds[2 * a][i] <= root.bounds[2 * a + 1][i] {
                    lo[a] = lo[a].min(root.bounds[2 * a][i]);
                    hi[a] = hi[a].max(root.bounds[2 * a + 1][i]);
                }
            }
        }
        let e: [f64; 3] = std::array::from_fn(|a| (hi[a] - lo[a]) as f64);
        let root_area = e[0] * e[1] + e[1] * e[2] + e[2] * e[0];
        let (mut leaves, mut blocks, mut children) = (0, 0, 0);
        let (mut sah_inner, mut sah_leaf) = (root_area, 0.0);
        for n in self.nodes.iter() {
            for i in 0..8 {
                if n.bounds[0][i] > n.bounds[1][i] {
                    continue;
                }
                children += 1;
                let c = n.child[i];
                if c & LEAF == 0 {
                    sah_inner += half_area(n, i);
                } else {
                    let k = self.leaf_ranges(c).1;
                    leaves += 1;
                    blocks += k;
                    sah_leaf += k as f64 * half_area(n, i);
                }
            }
        }
        let nodes = self.nodes.len();
        TreeStats {
            nodes,
            leaves,
            blocks,
            children_per_node: children as f64 / nodes as f64,
            sah_inner: sah_inner / root_area,
            sah_leaf: sah_leaf / root_area,
        }
    }

    /// Number of 8-wide nodes (for statistics).
    pub fn num_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Heap bytes of nodes, leaf data and patch pieces.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node8>()
            + self.tris.capacity() * std::mem::size_of::<Tri4>()
            + self.mixed.capacity() * std::mem::size_of::<MixedLeaf>()
            + self.others.capacity() * std::mem::size_of::<(Primitive, u32)>()
            + patch_store_bytes(&self.patches)
    }

    // BVH2 → BVH8 by dynamic programming over the BVH2 (Ylitie, Karras &
    // Laine 2017, "Efficient incoherent ray traversal on GPUs through
    // compressed wide BVHs", section 3.1): `cost[n][i]` is the least SAH
    // cost of subtree `n` spread over at most `i + 1` child slots of a wide
    // node, each slot a leaf or a wide node of its own. SAH constants as
    // Embree's builder: 1 per node test and 1 per 4-triangle block; another
    // primitive (sphere, patch piece) counts as 2 blocks.
    //
    // Measured and dropped on every node (kernel3, ae93a78; now charged
    // below 1/64 of the root's area, see `C_SPLIT`): charging half a node test
    // per binary split spread over a wide node's slots packs leaves fuller
    // (B: 2.65 -> 3.3 triangles per block) and sped bounce rays on A-T up
    // by 0-14% of Embree, but a room seen from inside (the Cornell box,
    // bench scene K) collapses into one node of wide leaves: K's bounce rays
    // -12%, and the renderer's Cornell box +9.4% instructions (callgrind,
    // 32x32 16 spp; tea set render -0.6%). A per-leaf cost
    // `area * (c + blocks)`, c = 0.5, 1, 2, gave more nodes and no gain.
    // The split charge only inside subtrees of at most 4 primitives (one
    // block; kernel5, c = 0.1-0.5) fills blocks (B: 2.97 -> 3.43 triangles
    // per block) but tests no fewer of them: per ray B bounce 2.08 -> 2.12
    // blocks, K 0.45 -> 0.49, B traversal instructions +0.4%; a block test
    // costs the same full or not. Up to 8 primitives: B 2.08 -> 2.28.
    // C_BLOCK against C_NODE = 1 (B, per ray bounce / shadow): 0.7: nodes
    // 7.88 / 7.49 -> 7.71 / 7.31, blocks 2.08 / 2.21 -> 2.26 / 2.38; 0.85:
    // 7.80 / 7.41, 2.17 / 2.29; 1.3: 7.92 / 7.53, 2.04 / 2.17; 2: 7.91 /
    // 7.53, 2.03 / 2.16. With a node step about 70 instructions and a block
    // about 100, none moves the work per ray by more than 0.5%. Leaves of
    // at most 4 triangles (one block; `MAX_LEAF_TRIS`) at 60abb9a: B bounce
    // nodes 7.48 -> 7.92, blocks 2.66 -> 2.07 per ray, and slower: 4
    // interleaved rounds, ours/E1 -1..-6% (A-T; C bounce +0.4%): a node
    // step costs more time than a block. At most 16: 7.46 nodes, 2.71
    // blocks.
    fn collapse(&mut self, bvh2: &Bvh2, prims: &[Primitive]) {
        const W: usize = 8;
        const C_NODE: f32 = 1.0;
        const C_BLOCK: f32 = 1.0;
        const C_OTHER: f32 = 2.0;
        // Opening a BVH2 node into two or more wide-node slots costs
        // `C_SPLIT` times its area (a traversal step of a binary split in a
        // top-down SAH: each entered slot is keyed, sorted, pushed and
        // popped), but only for nodes smaller than `1 / SPLIT_BELOW` of the
        // root's area. The charge packs leaves fuller (ae93a78 found it on
        // all nodes; reverted in ef47faf for the renderer's Cornell box).
        // Where a node's box spans a good part of the scene, as a room's
        // walls seen from inside it, its leaves are entered by most rays
        // whatever the SAH says, and fuller leaves there cost: the render
        // bench (Cornell box 128² 64 spp) ran 1.87 -> 1.57 Msamples/s with
        // the charge on every node, 1.87 -> 1.90 with it below 1/64 (2
        // rounds; 1/16: 1.84). 5 interleaved rounds, ours/E1 camera / bounce
        // / shadow: A 0.90 / 0.88 / 0.87 -> 0.93 / 0.91 / 0.91 (0.94 / 0.92 /
        // 0.93 on every node), B 0.90 / 0.89 / 0.88 -> 0.91 / 0.88 / 0.89,
        // C and T within +-0.02; ours16/E16 camera A 1.14 -> 1.22, B 1.12 ->
        // 1.17. The hits do not depend on the tree.
        const C_SPLIT: f32 = 0.5;
        const SPLIT_BELOW: f32 = 64.0;
        const MAX_LEAF_TRIS: u32 = 8;
        const MAX_LEAF_OTHERS: u32 = 4;
        let nodes = &bvh2.nodes;
        let split_area = nodes[0].aabb().half_area() / SPLIT_BELOW;
        let len = nodes.len();
        // Per slot count: 0 = as with one slot fewer, else the left child's
        // slots. `leaf[n]`: with one slot, `n` is a leaf (inner nodes: of
        // this many primitives). These two and `first` below are all
        // that is kept per node: costs and primitive counts live on an
        // evaluation stack of the post-order walk (depth-sized, so the
        // build's peak memory stays within the render budget).
        let mut split = vec![[0u8; W]; len];
        let mut leaf = vec![0u8; len];
        // The primitives in the walk's order (right subtree first, as the
        // leaves want them), and where each node's subtree starts in it: a
        // wide leaf's primitives are one range, not a second walk of its
        // subtree (those node reads were a fifth of the collapse's samples).
        // The walk's own node reads (40% of the samples after that) are a
        // pointer chase; prefetching the left child at the pre-visit did not
        // help (5 interleaved runs on A: median collapse 316 -> 349 ms).
        let mut order: Vec<u32> = Vec::with_capacity(bvh2.primitive_indices.len());
        let mut first = vec![0u32; len];
        struct Sub {
            cost: [f32; W],
            tris: u32,
            others: u32,
        }
        let mut vals: Vec<Sub> = Vec::new();
        // With triangles only (the usual case) the leaves' primitives need
        // not be looked up: those random reads were 12% of the collapse's
        // samples on the 1M torus.
        let all_tris = prims.iter().all(|p| matches!(p, Primitive::Triangle(_)));
        // (node, children done).
        let mut todo = vec![(0u32, false)];
        while let Some((n, done)) = todo.pop() {
            let node = &nodes[n as usize];
            if !done {
                first[n as usize] = order.len() as u32;
            }
            let area = node.aabb().half_area();
            if node.is_leaf() {
                let ids = &bvh2.primitive_indices
                    [node.first_index as usize..(node.first_index + node.prim_count) as usize];
                order.extend_from_slice(ids);
                let tris = if all_tris {
                    ids.len() as u32
                } else {
                    ids.iter().filter(|&&id| matches!(prims[id as usize], Primitive::Triangle(_))).count()
                        as u32
                };
                let others = ids.len() as u32 - tris;
                let blocks = tris.div_ceil(4) as f32 + C_OTHER * others as f32;
                vals.push(Sub { cost: [area * C_BLOCK * blocks; W], tris, others });
                leaf[n as usize] = 1;
                continue;
            }
            if !done {
                todo.extend([(n, true), (node.first_index, false), (node.first_index + 1, false)]);
                continue;
            }
            let (l, r) = (vals.pop().expect("left child"), vals.pop().expect("right child"));
            let (tris, others) = (l.tris + r.tris, l.others + r.others);
            let split_charge = if area < split_area { area * C_SPLIT } else { 0.0 };
            // Distribute i + 1 slots over the two children.
            let mut dist = [f32::INFINITY; W];
            let mut dist_k = [0u8; W];
            for i in 1..W {
                for k in 0..i {
                    let c = l.cost[k] + r.cost[i - 1 - k] + split_charge;
                    if c < dist[i] {
                        dist[i] = c;
                        dist_k[i] = k as u8 + 1;
                    }
                }
            }
            let inner = area * C_NODE + dist[W - 1];
            let leaf_cost = if tris <= MAX_LEAF_TRIS && others <= MAX_LEAF_OTHERS {
                area * C_BLOCK * (tris.div_ceil(4) as f32 + C_OTHER * others as f32)
            } else {
                f32::INFINITY
            };
            let n = n as usize;
            // At most MAX_LEAF_TRIS + MAX_LEAF_OTHERS primitives, unless
            // both costs are infinite (infinite boxes): then `u8::MAX`.
            leaf[n] = if leaf_cost <= inner { (tris + others).min(u8::MAX as u32) as u8 } else { 0 };
            let mut cost = [f32::INFINITY; W];
            cost[0] = leaf_cost.min(inner);
            split[n][0] = dist_k[W - 1];
            for i in 1..W {
                if dist[i] < cost[i - 1] {
                    cost[i] = dist[i];
                    split[n][i] = dist_k[i];
                } else {
                    cost[i] = cost[i - 1];
                }
            }
            vals.push(Sub { cost, tris, others });
            // Subtree sizes: the end of `n`'s range is where the walk is now.
            debug_assert!(order.len() - first[n] as usize == (tris + others) as usize);
        }
        // The primitive count of subtree `n` (only for leaves of infinite
        // boxes, whose count `leaf` does not hold).
        fn subtree_prims(nodes: &[obvhs::bvh2::node::Bvh2Node], n: u32) -> usize {
            let m = &nodes[n as usize];
            if m.is_leaf() {
                m.prim_count as usize
            } else {
                subtree_prims(nodes, m.first_index) + subtree_prims(nodes, m.first_index + 1)
            }
        }
        // The child slots of subtree `n` given `i + 1` slots.
        fn gather(
            nodes: &[obvhs::bvh2::node::Bvh2Node],
            split: &[[u8; 8]],
            n: u32,
            i: usize,
            out: &mut Vec<u32>,
        ) {
            let mut i = i;
            while i > 0 && split[n as usize][i] == 0 {
                i -= 1;
            }
            if i == 0 {
                out.push(n);
                return;
            }
            let k = split[n as usize][i] as usize;
            let l = nodes[n as usize].first_index;
            gather(nodes, split, l, k - 1, out);
            gather(nodes, split, l + 1, i - k, out);
        }
        // Work items: (BVH2 node made a wide node, slot to fill, depth).
        // The layout is this stack's order: a node's inner children get
        // consecutive slots, the last one's subtree follows. Measured and
        // dropped (B, bounce rays, callgrind cache simulation with a 32 KiB
        // L1 and a 512 KiB last level): depth-first orders with the first
        // lane's, the largest-area or the smallest-area child right after
        // its parent changed the last-level misses by -0.7..+0.0% (about 1.7
        // per ray; the bench's bounce rays start at neighbouring pixels'
        // hits and share most of their path), and wall-clock moved within
        // noise. Lane orders (leaves first, then inner nodes, each by area,
        // largest first; or by area alone), which set the occlusion order:
        // B shadow traversal instructions -2.3 / -2.1%, but C +0.6%, T +0.3%,
        // B bounce +1.2%; not a clear win.
        // The wide nodes, moved to `self.nodes` (huge pages) when done.
        let mut nodes8 = vec![EMPTY_NODE];
        let mut work = vec![(0u32, 0usize, 1usize)];
        let mut depth_max = 1;
        let mut kids = Vec::with_capacity(W);
        // Leaves get their block ranges here and their blocks after the walk,
        // so `tris` is allocated once at its final size: `Tri4` is aligned
        // to 32, and over-aligned vectors grow by allocate-copy-free (no
        // in-place `realloc`), which held two copies at the peak (the
        // 1000-instance stress render went 7% over its memory estimate).
        let mut leaves: Vec<(usize, usize)> = Vec::new();
        let mut blocks = 0usize;
        while let Some((id, slot, depth)) = work.pop() {
            depth_max = depth_max.max(depth);
            kids.clear();
            let node = &nodes[id as usize];
            if leaf[id as usize] != 0 {
                kids.push(id);
            } else {
                let k = split[id as usize][0] as usize;
                gather(nodes, &split, node.first_index, k - 1, &mut kids);
                gather(nodes, &split, node.first_index + 1, W - 1 - k, &mut kids);
            }
            debug_assert!(kids.len() <= W);
            let mut wide = EMPTY_NODE;
            for (lane, &c) in kids.iter().enumerate() {
                let n = &nodes[c as usize];
                let b = n.aabb();
                for a in 0..3 {
                    wide.bounds[2 * a][lane] = b.min[a];
                    wide.bounds[2 * a + 1][lane] = b.max[a];
                }
                wide.child[lane] = if leaf[c as usize] != 0 {
                    // All primitives of the subtree.
                    let start = first[c as usize] as usize;
                    let count = match leaf[c as usize] {
                        _ if n.is_leaf() => n.prim_count as usize,
                        u8::MAX => subtree_prims(nodes, c),
                        k => k as usize,
                    };
                    leaves.push((start, count));
                    self.add_leaf(&order[start..start + count], prims, &mut blocks)
                } else {
                    let child_slot = nodes8.len();
                    nodes8.push(EMPTY_NODE);
                    work.push((c, child_slot, depth + 1));
                    child_slot as u32
                };
            }
            wide.tri_leaves = wide
                .child
                .iter()
                .enumerate()
                .fold(0, |m, (i, &c)| m | (((c & (LEAF | MIXED)) == LEAF) as u32) << i);
            wide.live = wide.live_mask();
            nodes8[slot] = wide;
        }
        self.nodes = HugeBuf::from_slice(&nodes8);
        drop(nodes8);
        self.tris = HugeBuf::with_capacity(blocks);
        for (start, count) in leaves {
            self.fill_leaf(&order[start..start + count], prims);
        }
        debug_assert_eq!(self.tris.len(), blocks);
        self.stack_need = 7 * depth_max + 1;
        assert!(self.nodes.len() < 1 << 28, "packet leaf keys need node indices below 2^28");
    }

    /// The leaf code of primitives `ids`: its other primitives are stored,
    /// its triangles get the next `ceil(n / 4)` block slots from `blocks`
    /// (written by [`WideBvh::fill_leaf`], in the same leaf order).
    fn add_leaf(&mut self, ids: &[u32], prims: &[Primitive], blocks: &mut usize) -> u32 {
        let tri_start = *blocks;
        let other_start = self.others.len();
        let mut triangles = 0usize;
        for &id in ids {
            match prims[id as usize] {
                Primitive::Triangle(_) => triangles += 1,
                other => self.others.push((other, id)),
            }
        }
        *blocks += triangles.div_ceil(4);
        let tri_count = *blocks - tri_start;
        let other_count = self.others.len() - other_start;
        if other_count == 0
            && (1..=MAX_TRI_BLOCKS).contains(&tri_count)
            && tri_start + tri_count <= TRI_START_MASK as usize
        {
            LEAF | ((tri_count as u32 - 1) << TRI_COUNT_SHIFT) | tri_start as u32
        } else {
            let m = self.mixed.len();
            assert!(m < MIXED as usize, "too many leaves for the wide BVH");
            self.mixed.push(MixedLeaf {
                tri_start: tri_start as u32,
                tri_count: tri_count as u32,
                other_start: other_start as u32,
                other_count: other_count as u32,
            });
            LEAF | MIXED | m as u32
        }
    }

    /// Appends the triangle blocks of leaf `ids` to `tris`, 4 triangles per
    /// block in `ids` order (NaN vertices in unused lanes).
    fn fill_leaf(&mut self, ids: &[u32], prims: &[Primitive]) {
        let empty = Tri4 { p: [[[f32::NAN; 4]; 3]; 3], ids: [u32::MAX; 4] };
        let mut block = empty;
        let mut lane = 0;
        for &id in ids {
            if let Primitive::Triangle(p) = prims[id as usize] {
                for (k, v) in p.iter().enumerate() {
                    for a in 0..3 {
                        block.p[k][a][lane] = v[a];
                    }
                }
                block.ids[lane] = id;
                lane += 1;
                if lane == 4 {
                    self.tris.push(block);
                    block = empty;
                    lane = 0;
                }
            }
        }
        if lane > 0 {
            self.tris.push(block);
        }
    }

    /// The closest hit with `t` in `[ray.tmin, ray.tmax)`.
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if self.nodes.is_empty() {
            return None;
        }
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU has AVX2 (checked at build).
            return unsafe { self.intersect_avx2(ray) };
        }
        let r = RayPre::new(ray);
        self.intersect_with(&r, |_| (), |n, _, tmax, tn| test_node_portable(n, &r, tmax, tn))
    }

    /// Whether anything lies on the ray within `[ray.tmin, ray.tmax)`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU has AVX2 (checked at build).
            return unsafe { self.occluded_avx2(ray) };
        }
        let r = RayPre::new(ray);
        self.occluded_with(&r, |_| (), |n, _, tmax, tn| test_node_portable(n, &r, tmax, tn))
    }

    /// [`WideBvh::intersect`] on AVX2: the per-ray setup, the traversal and
    /// the leaf tests compiled into one function. Measured and dropped: the
    /// same kernel compiled with `avx2,avx512f,avx512vl` (32 registers, mask
    /// compares; LLVM still spilled the ray's broadcasts and used no ymm16+):
    /// two sessions of 5 and 7 interleaved rounds, ratios to Embree, B
    /// -3..+7%, C -10..+9%, T -5..+3%, K -4..-16%; no consistent gain.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    unsafe fn intersect_avx2(&self, ray: &Ray) -> Option<Hit> {
        // SAFETY: the CPU has AVX2 (checked at build).
        let mut r = unsafe { RayPre::new_avx2(ray) };
        r.row = NodeRay::scalars::<true>(&r);
        // The sign-chosen rows' offsets, pinned by `pin_rows` at each entry to
        // the inner nodes.
        let rows = node_rows(&r);
        self.intersect_with(
            &r,
            |r| unsafe { (NodeRay::loaded(r), pin_rows(rows)) },
            |n, p, tmax, tn| unsafe { test_node_rows_avx2(n, &p.0, &p.1, tmax, tn) },
        )
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    unsafe fn occluded_avx2(&self, ray: &Ray) -> bool {
        // SAFETY: the CPU has AVX2 (checked at build).
        let r = unsafe { RayPre::new_avx2(ray) };
        self.occluded_with(
            &r,
            |r| unsafe { NodeRay::pinned::<false>(r) },
            |n, p, tmax, tn| unsafe { test_node_pre_avx2::<false>(n, p, tmax, tn) },
        )
    }

    /// The closest hit of `r` from the root ([`WideBvh::closest_generic`]'s
    /// `prep` and `test`).
    #[inline(always)]
    fn intersect_with<P>(
        &self,
        r: &RayPre,
        prep: impl Fn(&RayPre) -> P,
        test: impl Fn(&Node8, &P, f32, &mut [f32; 8]) -> u32,
    ) -> Option<Hit> {
        let mut best = Best { t: r.ray.tmax, prim: u32::MAX, uv: Vec2::ZERO };
        self.with_stack(|stack| self.closest_generic(0, r, &mut best, stack, prep, test));
        (best.prim != u32::MAX).then_some(Hit { t: best.t, prim: best.prim, uv: best.uv })
    }

    /// Whether anything blocks `r`, from the root
    /// ([`WideBvh::occluded_generic`]'s `prep` and `test`).
    #[inline(always)]
    fn occluded_with<P>(
        &self,
        r: &RayPre,
        prep: impl Fn(&RayPre) -> P,
        test: impl Fn(&Node8, &P, f32, &mut [f32; 8]) -> u32,
    ) -> bool {
        self.with_stack(|stack| self.occluded_generic(0, r, stack, prep, test))
    }

    #[inline(always)]
    fn with_stack<R>(&self, f: impl FnOnce(&mut [MaybeUninit<u64>]) -> R) -> R {
        // One call of `f`, so that it is inlined here rather than outlined
        // as a closure called from two places.
        let mut fixed = [MaybeUninit::<u64>::uninit(); STACK_SIZE];
        let mut heap = Vec::new();
        let stack: &mut [MaybeUninit<u64>] = if self.stack_need <= STACK_SIZE {
            &mut fixed
        } else {
            heap.resize(self.stack_need, MaybeUninit::uninit());
            &mut heap
        };
        f(stack)
    }

    /// Front-to-back traversal of the subtree `root` (0: the whole tree; the
    /// per-ray packets finish subtrees with it). Stack entries are
    /// `tnear bits << 32 | node`; nodes farther than the current hit are
    /// skipped when popped. `prep` makes the node-test operands `test`
    /// takes, each time the traversal returns to inner nodes.
    #[inline(always)]
    fn closest_generic<P>(
        &self,
        root: u32,
        r: &RayPre,
        best: &mut Best,
        stack: &mut [MaybeUninit<u64>],
        prep: impl Fn(&RayPre) -> P,
        test: impl Fn(&Node8, &P, f32, &mut [f32; 8]) -> u32,
    ) {
        let mut sp = 0usize;
        let mut cur = root;
        let mut tn = [0.0f32; 8];
        let mut lim = best.tmax_incl();
        // Pops the next entry still nearer than the closest hit into `cur`,
        // or returns when there is none.
        macro_rules! pop {
            () => {
                loop {
                    if sp == 0 {
                        return;
                    }
                    sp -= 1;
                    // SAFETY: entries below `sp` were written above.
                    let k = unsafe { stack.get_unchecked(sp).assume_init() };
                    if f32::from_bits((k >> 32) as u32) <= best.t * ROBUST_FAR {
                        cur = k as u32;
                        break;
                    }
                }
            };
        }
        loop {
            // The inner nodes, in a loop of their own: the ray's node-test
            // broadcasts stay in registers here and are reloaded after a
            // leaf (as one loop with the leaf code, LLVM kept them on the
            // stack and reloaded them in every node test).
            let p = prep(r);
            while cur & LEAF == 0 {
                // SAFETY: inner child indices were written by `collapse`.
                let node = unsafe { self.nodes.get_unchecked(cur as usize) };
                let mut mask = test(node, &p, best.t, &mut tn);
                if mask == 0 {
                    pop!();
                    continue;
                }
                self.prefetch_leaves(node, mask);
                // One child: entered, no stack traffic.
                let i0 = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if mask == 0 {
                    cur = node.child[i0];
                    continue;
                }
                // Two: the farther pushed, the nearer entered (keys
                // compare as `(tnear, child)`, so the order is that of
                // the sort below).
                let key = |i: usize| ((tn[i].max(0.0).to_bits() as u64) << 32) | node.child[i] as u64;
                let i1 = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                debug_assert!(sp + 1 + (mask.count_ones() as usize) < stack.len());
                if mask == 0 {
                    let (k0, k1) = (key(i0), key(i1));
                    let (near, far) = if k0 < k1 { (k0, k1) } else { (k1, k0) };
                    // SAFETY: `stack_need` bounds the depth (7 per level).
                    unsafe { stack.get_unchecked_mut(sp).write(far) };
                    sp += 1;
                    cur = near as u32;
                    continue;
                }
                // (Measured and dropped: this block and the packet
                // traversal's as one `#[inline(always)]` helper, keys by
                // closure: single rays +2.8% instructions on B bounce,
                // +3.0% camera, +1.3% K camera; packets -1% on B.)
                // Three or more: sorted by entry distance into place on
                // the stack (far-to-near), then the nearest is popped and
                // entered. The keys are made for all eight lanes at once
                // (SIMD) and each is stored whole: written as two 32-bit
                // halves (as LLVM did with `key` here), the sort's
                // 64-bit reloads of them missed store forwarding (single
                // camera rays ran 17% slower on B with the same
                // instruction count).
                let keys: [u64; 8] =
                    std::array::from_fn(|i| ((tn[i].max(0.0).to_bits() as u64) << 32) | node.child[i] as u64);
                let base = sp;
                // SAFETY: `stack_need` bounds the depth (7 per level, and
                // the one entered); entries `base..sp` were written here.
                unsafe {
                    stack.get_unchecked_mut(sp).write(keys[i0]);
                    sp += 1;
                    insert_sorted(stack, base, &mut sp, keys[i1]);
                    while mask != 0 {
                        let i = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        insert_sorted(stack, base, &mut sp, keys[i]);
                    }
                    sp -= 1;
                    cur = stack.get_unchecked(sp).assume_init() as u32;
                }
                continue;
            }
            self.leaf_closest_lim(cur, r, best, &mut lim);
            pop!();
        }
    }

    /// Whether anything blocks `r` within the subtree `root` (0: the whole
    /// tree; the per-ray packets finish subtrees with it). Children are
    /// entered in node order, not nearest first: sorting them
    /// by entry distance as in `closest_generic` lost on shadow rays (two
    /// sessions of 5 and 7 interleaved rounds, ratio to Embree: B 0.95-1.00,
    /// C 0.99-1.03, T 0.88-0.91, K 0.87-0.96). Testing a node's triangle
    /// leaves at once, before its inner children are entered, lost too (5
    /// interleaved rounds, ours/E1 A/B/C/T 0.85/0.87/0.92/0.96 ->
    /// 0.83/0.85/0.90/0.95; K 1.66 -> 1.76). `prep` makes the node-test
    /// operands `test` takes, each time the traversal returns to inner
    /// nodes.
    #[inline(always)]
    fn occluded_generic<P>(
        &self,
        root: u32,
        r: &RayPre,
        stack: &mut [MaybeUninit<u64>],
        prep: impl Fn(&RayPre) -> P,
        test: impl Fn(&Node8, &P, f32, &mut [f32; 8]) -> u32,
    ) -> bool {
        let tmax = r.ray.tmax;
        let mut sp = 0usize;
        let mut cur = root;
        let mut tn = [0.0f32; 8];
        macro_rules! pop {
            () => {
                if sp == 0 {
                    return false;
                }
                sp -= 1;
                // SAFETY: entries below `sp` were written above.
                cur = unsafe { stack.get_unchecked(sp).assume_init() } as u32;
            };
        }
        loop {
            // The inner nodes in a loop of their own, entered after each
            // leaf: `prep` makes the node-test operands there (see
            // `NodeRay`).
            let p = prep(r);
            while cur & LEAF == 0 {
                // SAFETY: inner child indices were written by `collapse`.
                let node = unsafe { self.nodes.get_unchecked(cur as usize) };
                let mut mask = test(node, &p, tmax, &mut tn);
                if mask == 0 {
                    pop!();
                    continue;
                }
                self.prefetch_leaves(node, mask);
                let first = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                while mask != 0 {
                    let i = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    debug_assert!(sp < stack.len());
                    // SAFETY: `stack_need` bounds the depth (7 per level;
                    // callers from an inner `root` pass the rest of theirs).
                    unsafe { stack.get_unchecked_mut(sp).write(node.child[i] as u64) };
                    sp += 1;
                }
                cur = node.child[first];
            }
            if self.leaf_occluded(cur, r) {
                return true;
            }
            pop!();
        }
    }

    /// Prefetches the first triangle block of every triangle leaf among
    /// the children in `mask`, so that the cache misses of the leaves a ray
    /// enters overlap instead of coming one after another when it gets
    /// there (a leaf block is 160 bytes aligned to 32: three cache lines).
    /// Prefetching the entered inner children too (four lines each) lost
    /// on most scenes and ray sets (4 and 7 interleaved rounds, BCTK:
    /// -13..+4%, C camera -11..-13%); again at 60abb9a, as Embree's BVH8
    /// loop does it (every hit inner child): 3 rounds, ours/E1 A-T +1..-11%
    /// (T camera -11%, C and T bounce -6..-8%). Skipping it when only one
    /// child is hit (so a leaf entered at once is not prefetched; closest
    /// and occlusion) cut B's traversal instructions by 5.2% on bounce and
    /// 4.5% on shadow rays (callgrind) but ran slower: 7 interleaved rounds,
    /// ours/E1 bounce 0.866 -> 0.854, shadow 0.831 -> 0.807. Presumably the early request
    /// overlaps the branches before the leaf's own load; time follows memory
    /// latency here more than instruction counts. Dropping the prefetch
    /// altogether: ours/E1 camera / bounce / shadow -3 / -2 / -2% (3 rounds
    /// of 5). Within noise: prefetching the node on top of the stack when
    /// entering a leaf (B, 4 rounds: bounce -0.5%, shadow +1%); prefetching
    /// the second block of two-block leaves as well (3 rounds, A-T within
    /// +-2% but C bounce +6%).
    #[inline(always)]
    fn prefetch_leaves(&self, node: &Node8, mask: u32) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            for i in Bits(mask & node.tri_leaves) {
                let start = (node.child[i] & TRI_START_MASK) as usize;
                let p = self.tris.as_ptr().wrapping_add(start) as *const i8;
                // SAFETY: prefetches never fault; `start` indexes `tris`.
                unsafe {
                    _mm_prefetch::<_MM_HINT_T0>(p);
                    _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64));
                    _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(128));
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (node, mask);
    }

    #[inline(always)]
    fn leaf_ranges(&self, leaf: u32) -> (usize, usize, usize, usize) {
        if leaf & MIXED == 0 {
            let start = (leaf & TRI_START_MASK) as usize;
            let count = ((leaf & !LEAF) >> TRI_COUNT_SHIFT) as usize + 1;
            (start, count, 0, 0)
        } else {
            // SAFETY: `add_leaf` made the index of a `mixed` entry.
            let m = unsafe { *self.mixed.get_unchecked((leaf & !(LEAF | MIXED)) as usize) };
            (m.tri_start as usize, m.tri_count as usize, m.other_start as usize, m.other_count as usize)
        }
    }

    /// The closest hit in leaf `leaf`, into `best` (the packets' entry).
    #[inline(always)]
    fn leaf_closest(&self, leaf: u32, r: &RayPre, best: &mut Best) {
        let mut lim = best.tmax_incl();
        self.leaf_closest_lim(leaf, r, best, &mut lim);
    }

    /// [`WideBvh::leaf_closest`] where `lim` is
    /// `best.tmax_incl()`, kept by the caller across leaves and updated
    /// here when `best` changes (instead of recomputed per block).
    #[inline(always)]
    fn leaf_closest_lim(&self, leaf: u32, r: &RayPre, best: &mut Best, lim: &mut f32) {
        let (tris, others) = self.leaf_slices(leaf);
        self.leaf_closest_in(tris, others, r, best, lim);
    }

    /// The triangle blocks and other primitives of leaf `leaf`: decoded
    /// once per leaf by the packets, which then test each of their rays.
    #[inline(always)]
    fn leaf_slices(&self, leaf: u32) -> (&[Tri4], &[(Primitive, u32)]) {
        let (ts, tc, os, oc) = self.leaf_ranges(leaf);
        // SAFETY: `collapse` wrote the leaf ranges into `tris` and `others`.
        unsafe { (self.tris.get_unchecked(ts..ts + tc), self.others.get_unchecked(os..os + oc)) }
    }

    /// [`WideBvh::leaf_closest_lim`] on a leaf's [`WideBvh::leaf_slices`].
    #[inline(always)]
    fn leaf_closest_in(
        &self,
        tris: &[Tri4],
        others: &[(Primitive, u32)],
        r: &RayPre,
        best: &mut Best,
        lim: &mut f32,
    ) {
        for b in tris {
            tri4_closest(b, r, best, lim);
        }
        for (p, id) in others {
            let ray = Ray { tmax: *lim, ..r.ray };
            if let Some((t, uv)) = p.intersect(&ray, &r.shear, &self.patches)
                && best.beaten_by(t, *id)
            {
                *best = Best { t, prim: *id, uv };
                *lim = best.tmax_incl();
            }
        }
    }

    #[inline(always)]
    fn leaf_occluded(&self, leaf: u32, r: &RayPre) -> bool {
        let (ts, tc, os, oc) = self.leaf_ranges(leaf);
        // SAFETY: `collapse` wrote the leaf ranges into `tris` and `others`.
        let (tris, others) =
            unsafe { (self.tris.get_unchecked(ts..ts + tc), self.others.get_unchecked(os..os + oc)) };
        for b in tris {
            if tri4_any(b, r) {
                return true;
            }
        }
        others.iter().any(|(p, _)| p.intersect(&r.ray, &r.shear, &self.patches).is_some())
    }
}

/// The set bits of a mask, lowest first.
struct Bits(u32);

impl Iterator for Bits {
    type Item = usize;
    #[inline(always)]
    fn next(&mut self) -> Option<usize> {
        if self.0 == 0 {
            return None;
        }
        let i = self.0.trailing_zeros() as usize;
        self.0 &= self.0 - 1;
        Some(i)
    }
}

mod packet;
pub use packet::PACKET;

fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether this CPU has AVX2 and POPCNT (every AVX2 CPU has both), which
/// every `avx2,popcnt` kernel needs (also chooses the renderer's AVX2 tile
/// code). `avx2` alone does not let LLVM emit `popcnt`: every `count_ones`
/// in those kernels was a bit-twiddling sequence.
pub(crate) fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("popcnt")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

// ---------------------------------------------------------------------------
// Node tests: the 8 child boxes against the ray in [tmin, tmax]; returns the
// hit mask and writes the entry distances.

/// The AVX2 node test of ray `r` (its operands broadcast here, for LLVM
/// to hoist; [`test_node_pre_avx2`] does the arithmetic).
///
/// # Safety
/// The CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn test_node_avx2<const FOLD: bool>(n: &Node8, r: &RayPre, tmax: f32, tnear: &mut [f32; 8]) -> u32 {
    // SAFETY: the caller's CPU has AVX2.
    unsafe { test_node_pre_avx2::<FOLD>(n, &NodeRay::plain::<FOLD>(r), tmax, tnear) }
}

/// A ray's node-test operands in AVX lanes. The single-ray kernels run the
/// inner nodes as a loop of their own inside the loop of leaves and make
/// these at its entry, after each leaf, in a way LLVM cannot hoist
/// ([`NodeRay::pinned`], [`NodeRay::loaded`]): then the eight live in
/// registers over the inner nodes. Hoisted to the kernel's entry
/// ([`NodeRay::plain`], as before), they lived on the stack across the
/// leaf code and were reloaded in every node test: 47 instructions per
/// node test, now 34 (Embree's is 24: its non-robust FMA form with per-ray
/// row registers).
///
/// 7 interleaved rounds, `LOFT_BENCH_CPU=3`, ours/E1 at 7d8cf7d -> with
/// these: camera A 0.94 -> 0.96, B 0.91 -> 0.94, C 1.08 -> 1.14, T 1.11 ->
/// 1.19; bounce A 0.92 -> 0.95, B 0.89 -> 0.91, C 0.91 -> 0.94, T 0.96 ->
/// 0.99; shadow A 0.90 -> 0.93, B 0.89 -> 0.92, C 0.93 -> 0.98, T 0.98 ->
/// 1.02, K 1.64 -> 1.80; ours16/E16 within +-0.01 on A-T.
///
/// Measured and dropped: the closest-hit kernel with [`NodeRay::pinned`]
/// (bounce -3..-5%: the unpinned broadcasts before the `asm!` stayed live
/// across the kernel and were reloaded in the inner-node loop), or with
/// the sort of three or more children out of line as well (the call
/// clobbers every vector register: all operands back on the stack);
/// occlusion with operands loaded as the closest-hit kernel's (eight
/// separate loads: shadow -3..-4%; from [`RayPre::row`]: single rays
/// within +-0.01, the hybrid 16-ray shadow streams -5..-11%).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct NodeRay {
    o: [std::arch::x86_64::__m256; 3],
    /// `-rdir` for the folded form (`FOLD`), else `rdir`.
    rdir: [std::arch::x86_64::__m256; 3],
    tmin: std::arch::x86_64::__m256,
    robust: std::arch::x86_64::__m256,
}

#[cfg(target_arch = "x86_64")]
impl NodeRay {
    /// `[o, ±rdir, tmin, ROBUST_FAR]`: `-rdir` for the folded form.
    #[inline(always)]
    fn scalars<const FOLD: bool>(r: &RayPre) -> [f32; 8] {
        let s = if FOLD { -1.0 } else { 1.0 };
        let (o, d) = (r.o(), r.rdir);
        [o[0], o[1], o[2], s * d[0], s * d[1], s * d[2], r.ray.tmin, ROBUST_FAR]
    }

    #[inline(always)]
    fn from_lanes(v: [std::arch::x86_64::__m256; 8]) -> NodeRay {
        NodeRay { o: [v[0], v[1], v[2]], rdir: [v[3], v[4], v[5]], tmin: v[6], robust: v[7] }
    }

    /// Plain broadcasts, which LLVM hoists to the kernel's entry (and, in
    /// the single-ray kernels, keeps on the stack across the leaf code:
    /// reloaded in every node test).
    ///
    /// # Safety
    /// The CPU has AVX2.
    #[target_feature(enable = "avx2,popcnt")]
    #[inline]
    unsafe fn plain<const FOLD: bool>(r: &RayPre) -> NodeRay {
        use std::arch::x86_64::*;
        Self::from_lanes(Self::scalars::<FOLD>(r).map(|x| _mm256_set1_ps(x)))
    }

    /// The broadcasts each passed through an empty `asm!`, which LLVM
    /// cannot hoist: made each time the traversal returns to inner nodes
    /// (`occluded_generic`), they live in registers there.
    ///
    /// # Safety
    /// The CPU has AVX2.
    #[target_feature(enable = "avx2,popcnt")]
    #[inline]
    unsafe fn pinned<const FOLD: bool>(r: &RayPre) -> NodeRay {
        use std::arch::x86_64::*;
        Self::from_lanes(Self::scalars::<FOLD>(r).map(|x| {
            let mut v = _mm256_set1_ps(x);
            // SAFETY: an empty asm block with a register operand.
            unsafe {
                std::arch::asm!("/* {0} */", inout(ymm_reg) v, options(nomem, nostack, preserves_flags))
            };
            v
        }))
    }

    /// Each broadcast an `asm!` load from [`RayPre::row`], so that no value
    /// before it is left for LLVM to hoist either (`closest_generic`:
    /// pinned values there kept their unpinned inputs live across the
    /// whole kernel, reloaded in the inner-node loop). One asm block with
    /// one address register: eight separate loads from where the ray
    /// holds each value kept eight addresses in registers, rematerialized
    /// at every node (5 interleaved rounds, ours/E1 bounce -2..-3%); the
    /// same block on a local row lost 6-8% (LLVM then kept leaf values on
    /// the stack, reloaded in the inner-node loop).
    ///
    /// # Safety
    /// The CPU has AVX2.
    #[target_feature(enable = "avx2,popcnt")]
    #[inline]
    unsafe fn loaded(r: &RayPre) -> NodeRay {
        use std::arch::x86_64::*;
        let (v0, v1, v2, v3, v4, v5, v6, v7): (
            __m256,
            __m256,
            __m256,
            __m256,
            __m256,
            __m256,
            __m256,
            __m256,
        );
        // SAFETY: reads the eight f32 of `r.row`.
        unsafe {
            std::arch::asm!(
                "vbroadcastss {0}, dword ptr [{b}]",
                "vbroadcastss {1}, dword ptr [{b} + 4]",
                "vbroadcastss {2}, dword ptr [{b} + 8]",
                "vbroadcastss {3}, dword ptr [{b} + 12]",
                "vbroadcastss {4}, dword ptr [{b} + 16]",
                "vbroadcastss {5}, dword ptr [{b} + 20]",
                "vbroadcastss {6}, dword ptr [{b} + 24]",
                "vbroadcastss {7}, dword ptr [{b} + 28]",
                out(ymm_reg) v0, out(ymm_reg) v1, out(ymm_reg) v2, out(ymm_reg) v3,
                out(ymm_reg) v4, out(ymm_reg) v5, out(ymm_reg) v6, out(ymm_reg) v7,
                b = in(reg) r.row.as_ptr(),
                options(readonly, nostack, preserves_flags),
            );
        }
        Self::from_lanes([v0, v1, v2, v3, v4, v5, v6, v7])
    }
}

/// [`test_node_avx2`] on a [`NodeRay`].
///
/// # Safety
/// The CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn test_node_pre_avx2<const FOLD: bool>(
    n: &Node8,
    p: &NodeRay,
    tmax: f32,
    tnear: &mut [f32; 8],
) -> u32 {
    use std::arch::x86_64::*;
    let rows = n.bounds.as_ptr() as *const f32;
    // SAFETY: `Node8` is 64-byte aligned and each row is 8 floats.
    unsafe {
        // `(o - b) * -rdir`: the bits of `(b - o) * rdir` (rounding is odd
        // in both operands; only an exact 0 may change its sign, which no
        // comparison sees), with the box row as the subtraction's memory
        // operand instead of a load of its own.
        macro_rules! slab {
            ($row:expr, $a:expr) => {
                if FOLD {
                    _mm256_mul_ps(_mm256_sub_ps(p.o[$a], _mm256_load_ps(rows.add(8 * $row))), p.rdir[$a])
                } else {
                    _mm256_mul_ps(_mm256_sub_ps(_mm256_load_ps(rows.add(8 * $row)), p.o[$a]), p.rdir[$a])
                }
            };
        }
        // Near and far per axis as the min and max of the two planes'
        // products: the same values as the sign-chosen rows (a box row is
        // finite, so no product is NaN, and equal products have equal bits:
        // both are `(o - b) * -rdir` or `(b - o) * rdir` of the same zero),
        // with the rows at fixed offsets instead of per-ray row registers.
        // Inverted (empty) boxes would pass; `live` masks them. vs the
        // sign-chosen rows (callgrind, accel bench B single rays): bounce
        // 113.5 -> 111.8 M, shadow 111.2 -> 110.2 M, camera 192.9 -> 187.9 M;
        // render 32x32 16 spp 85.41 -> 85.22 M. 8 interleaved rounds, ours/E1:
        // camera A/C/T 0.87/1.01/1.02 -> 0.90/1.05/1.07, bounce and shadow
        // within +-0.02 (A-T).
        //
        // Measured and dropped: one FMA per plane, `b * rdir + (-o * rdir)`
        // as Embree does, made conservative by `-o * rdir` moved one ulp to
        // the safe side per plane (12 fewer vector operations per node with
        // sign-chosen rows). 4-5 interleaved rounds, ours/E1, B/C: with the
        // sign-chosen rows at per-ray offsets, camera 0.90/1.05 ->
        // 0.85/0.95, bounce 0.88/0.89 -> 0.84/0.86, shadow 0.86/0.89 ->
        // 0.88/0.91 (LLVM kept the nine broadcasts and three row offsets on
        // the stack; callgrind camera +6%); the same with the leaf tests out
        // of line (then all nine broadcasts stay in registers; 6 rounds,
        // A-T): camera +1..+3%, bounce -2..-7%, shadow -1..-5%; with these
        // fixed rows and two addends per axis, all within +-0.02. Once more
        // with the operands in registers (eleven broadcasts from one `asm!`
        // as `NodeRay::loaded`, one addend spilled; each plane is still a
        // load and an FMA, since x86's FMA overwrites one of its operands,
        // so no fewer instructions than the subtract and multiply): 3
        // interleaved rounds, ours/E1 camera -2..-10%, bounce -2..-4%, shadow
        // -7..-10% (A-T). One shared rounding bound for the three axes
        // instead is not usable: a zero direction component (reciprocal
        // 1e30) makes it huge.
        //
        // Also dropped: `ROBUST_FAR` folded into the far plane's reciprocal
        // (`rdir * (1 + 4 eps)` per row parity, which covers its four
        // roundings; ten operands, no multiply per node, all in registers).
        // 5 interleaved rounds, ours/E1: bounce A -2%, B and C +2%, T 0;
        // shadow -1..-5% (A-T), K -22%; ours16 bounce -6..-8%.
        let (x0, x1) = (slab!(0, 0), slab!(1, 0));
        let (y0, y1) = (slab!(2, 1), slab!(3, 1));
        let (z0, z1) = (slab!(4, 2), slab!(5, 2));
        let (nx, fx) = (_mm256_min_ps(x0, x1), _mm256_max_ps(x0, x1));
        let (ny, fy) = (_mm256_min_ps(y0, y1), _mm256_max_ps(y0, y1));
        let (nz, fz) = (_mm256_min_ps(z0, z1), _mm256_max_ps(z0, z1));
        let t0 = _mm256_max_ps(_mm256_max_ps(nx, ny), _mm256_max_ps(nz, p.tmin));
        let t1 = _mm256_min_ps(_mm256_min_ps(fx, fy), _mm256_min_ps(fz, _mm256_set1_ps(tmax)));
        let t1 = _mm256_mul_ps(t1, p.robust);
        _mm256_storeu_ps(tnear.as_mut_ptr(), t0);
        _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(t0, t1)) as u32 & n.live
    }
}

/// Byte offsets in a [`Node8`] of the near and far rows of each axis for
/// ray `r`: `[near x, far x, near y, far y, near z, far z]`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn node_rows(r: &RayPre) -> [usize; 6] {
    let n = [0, 1, 2].map(|a| r.near(a));
    [32 * n[0], 32 * (n[0] ^ 1), 32 * n[1], 32 * (n[1] ^ 1), 32 * n[2], 32 * (n[2] ^ 1)]
}

/// `rows` through an empty `asm!` each (kept in registers over the inner
/// nodes, as [`NodeRay::pinned`]).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn pin_rows(mut rows: [usize; 6]) -> [usize; 6] {
    // SAFETY: an empty asm block with register operands.
    unsafe {
        std::arch::asm!(
            "/* {0} {1} {2} {3} {4} {5} */",
            inout(reg) rows[0], inout(reg) rows[1], inout(reg) rows[2],
            inout(reg) rows[3], inout(reg) rows[4], inout(reg) rows[5],
            options(nomem, nostack, preserves_flags)
        );
    }
    rows
}

/// The folded node test on the sign-chosen rows at `rows`
/// ([`node_rows`]): no min/max of each axis's two planes, and no `live`
/// mask (an empty lane's `+inf..-inf` box is entered at `+inf`); the
/// same mask and entry distances as [`test_node_portable`]. The
/// closest-hit kernel's node test (29 instructions against the min/max
/// form's 35): the row offsets pinned in general-purpose registers at the
/// inner-node loop's entry as the vector operands are ([`pin_rows`]; five
/// of the six stay there). 5 interleaved rounds against the min/max form,
/// ours/E1: camera A/B/C/T 0.95/0.92/1.09/1.14 -> 0.98/0.95/1.12/1.15,
/// bounce 0.94/0.91/0.92/0.97 -> 0.97/0.92/0.94/1.00; K camera 2.37 ->
/// 2.25, bounce 2.25 -> 2.18. In the occlusion kernel and the hybrid
/// streams' single-ray finish as well (5 rounds): single shadow rays
/// within +-2% (A-T), K -8%, ours16 shadow A -4.5%, B -2.7%; kept to
/// closest hits. (Measured earlier, with the offsets spilled and reloaded
/// per node, sign-chosen rows had lost to the min/max form.)
///
/// # Safety
/// The CPU has AVX2; `p` is the folded form's.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn test_node_rows_avx2(
    n: &Node8,
    p: &NodeRay,
    rows: &[usize; 6],
    tmax: f32,
    tnear: &mut [f32; 8],
) -> u32 {
    use std::arch::x86_64::*;
    let base = n.bounds.as_ptr() as *const u8;
    // SAFETY: every offset is a row of `n.bounds` (32-byte aligned).
    unsafe {
        let plane = |k: usize, a: usize| {
            _mm256_mul_ps(_mm256_sub_ps(p.o[a], _mm256_load_ps(base.add(rows[k]) as *const f32)), p.rdir[a])
        };
        let t0 = _mm256_max_ps(_mm256_max_ps(plane(0, 0), plane(2, 1)), _mm256_max_ps(plane(4, 2), p.tmin));
        let t1 = _mm256_min_ps(
            _mm256_min_ps(plane(1, 0), plane(3, 1)),
            _mm256_min_ps(plane(5, 2), _mm256_set1_ps(tmax)),
        );
        let t1 = _mm256_mul_ps(t1, p.robust);
        _mm256_storeu_ps(tnear.as_mut_ptr(), t0);
        _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(t0, t1)) as u32
    }
}

#[allow(clippy::needless_range_loop)] // lane loops
#[inline(always)]
fn test_node_portable(n: &Node8, r: &RayPre, tmax: f32, tnear: &mut [f32; 8]) -> u32 {
    let mut mask = 0;
    for i in 0..8 {
        let mut t0 = r.ray.tmin;
        let mut t1 = tmax;
        for a in 0..3 {
            let tn = (n.bounds[r.near(a)][i] - r.o()[a]) * r.rdir[a];
            let tf = (n.bounds[r.near(a) ^ 1][i] - r.o()[a]) * r.rdir[a];
            t0 = if tn > t0 { tn } else { t0 };
            t1 = if tf < t1 { tf } else { t1 };
        }
        tnear[i] = t0;
        mask |= ((t0 <= t1 * ROBUST_FAR) as u32) << i;
    }
    mask
}

// ---------------------------------------------------------------------------
// Four watertight triangle tests at once. The arithmetic mirrors
// `intersect_triangle` operation by operation (no FMA), so t and the
// barycentrics are bit-identical; lanes with an edge function exactly 0 take
// the scalar path (it falls back to double precision there).

/// Lane results: valid mask, t, b1, b2.
#[inline(always)]
fn tri4_lanes(b: &Tri4, r: &RayPre, tmax: f32) -> (u32, [f32; 4], [f32; 4], [f32; 4], u32) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86_64; `Tri4` rows are 16-byte aligned;
        // the shear's axes are < 3.
        unsafe {
            // The axes are < 3 (`permutation`); unchecked reads, so that no
            // bounds check runs per ray and per leaf.
            let ([kx, ky, kz], s) = r.shear.axes();
            debug_assert!(kx < 3 && ky < 3 && kz < 3);
            let ld = |v: usize, a: usize| _mm_load_ps(b.p[v].get_unchecked(a).as_ptr());
            let o = |a: usize| _mm_set1_ps(*r.o().get_unchecked(a));
            let (ox, oy, oz) = (o(kx), o(ky), o(kz));
            let (sx, sy, sz) = (_mm_set1_ps(s[0]), _mm_set1_ps(s[1]), _mm_set1_ps(s[2]));
            let vert = |v: usize| {
                let x = _mm_sub_ps(ld(v, kx), ox);
                let y = _mm_sub_ps(ld(v, ky), oy);
                let z = _mm_sub_ps(ld(v, kz), oz);
                (_mm_sub_ps(x, _mm_mul_ps(sx, z)), _mm_sub_ps(y, _mm_mul_ps(sy, z)), _mm_mul_ps(sz, z))
            };
            let (ax, ay, az) = vert(0);
            let (bx, by, bz) = vert(1);
            let (cx, cy, cz) = vert(2);
            let u = _mm_sub_ps(_mm_mul_ps(cx, by), _mm_mul_ps(cy, bx));
            let v = _mm_sub_ps(_mm_mul_ps(ax, cy), _mm_mul_ps(ay, cx));
            let w = _mm_sub_ps(_mm_mul_ps(bx, ay), _mm_mul_ps(by, ax));
            let zero = _mm_setzero_ps();
            let zm =
                _mm_or_ps(_mm_or_ps(_mm_cmpeq_ps(u, zero), _mm_cmpeq_ps(v, zero)), _mm_cmpeq_ps(w, zero));
            // Inside: on lanes without a zero edge function (the others go
            // to the scalar test), "not some < 0 and some > 0" is "all three
            // signs equal", the sign bit of `(u ^ v) | (u ^ w)` clear. NaN
            // lanes (unused, or NaN vertices) fail the `t` range test below.
            // With those signs equal and nonzero, `det` is nonzero (a sum of
            // same-signed nonzero floats), so `det != 0` needs no test. vs
            // six compares and `det != 0` (callgrind, accel bench B single
            // rays: bounce 115.9 -> 113.5 M, shadow 112.2 -> 111.2 M, camera
            // 195.5 -> 192.9 M; render 32x32 16 spp 86.16 -> 85.41 M).
            let mixed = _mm_or_ps(_mm_xor_ps(u, v), _mm_xor_ps(u, w));
            // The division for every block, even if no lane is inside all
            // three edges: a branch skipping it when no lane can hit lost
            // 3-6% on single-ray bounce and shadow rays and 2-3% on packet
            // camera rays (5 interleaved rounds, B/C/T, ratios to Embree).
            let det = _mm_add_ps(_mm_add_ps(u, v), w);
            let ts = _mm_add_ps(_mm_add_ps(_mm_mul_ps(u, az), _mm_mul_ps(v, bz)), _mm_mul_ps(w, cz));
            let inv = _mm_div_ps(_mm_set1_ps(1.0), det);
            let t = _mm_mul_ps(ts, inv);
            let ok = _mm_andnot_ps(
                mixed,
                _mm_and_ps(_mm_cmpge_ps(t, _mm_set1_ps(r.ray.tmin)), _mm_cmplt_ps(t, _mm_set1_ps(tmax))),
            );
            let zmask = _mm_movemask_ps(zm) as u32;
            let mask = _mm_movemask_ps(ok) as u32 & !zmask;
            let mut out = ([0.0f32; 4], [0.0f32; 4], [0.0f32; 4]);
            if mask != 0 {
                _mm_storeu_ps(out.0.as_mut_ptr(), t);
                _mm_storeu_ps(out.1.as_mut_ptr(), _mm_mul_ps(v, inv));
                _mm_storeu_ps(out.2.as_mut_ptr(), _mm_mul_ps(w, inv));
            }
            (mask, out.0, out.1, out.2, zmask)
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = tmax;
        let _ = (b, r);
        (0, [0.0; 4], [0.0; 4], [0.0; 4], 0xF)
    }
}

#[inline(always)]
fn tri4_closest(b: &Tri4, r: &RayPre, best: &mut Best, lim: &mut f32) {
    let (mut mask, t, b1, b2, mut zmask) = tri4_lanes(b, r, *lim);
    if mask != 0 {
        while mask != 0 {
            let i = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if best.beaten_by(t[i], b.ids[i]) {
                *best = Best { t: t[i], prim: b.ids[i], uv: Vec2::new(b1[i], b2[i]) };
            }
        }
        *lim = best.tmax_incl();
    }
    while zmask != 0 {
        let i = zmask.trailing_zeros() as usize;
        zmask &= zmask - 1;
        if b.ids[i] == u32::MAX {
            continue;
        }
        let ray = Ray { tmax: *lim, ..r.ray };
        if let Some((t, uv)) = intersect_triangle(&ray, &r.shear, &b.vertices(i))
            && best.beaten_by(t, b.ids[i])
        {
            *best = Best { t, prim: b.ids[i], uv };
            *lim = best.tmax_incl();
        }
    }
}

#[inline(always)]
fn tri4_any(b: &Tri4, r: &RayPre) -> bool {
    let (mask, _, _, _, mut zmask) = tri4_lanes(b, r, r.ray.tmax);
    if mask != 0 {
        return true;
    }
    while zmask != 0 {
        let i = zmask.trailing_zeros() as usize;
        zmask &= zmask - 1;
        if b.ids[i] != u32::MAX && intersect_triangle(&r.ray, &r.shear, &b.vertices(i)).is_some() {
            return true;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::scenes::bumpy_torus;

    /// obvhs builds in parallel on the caller's rayon pool; the tree (and so
    /// every hit, and the image) must not depend on how many threads it has.
    /// 100k triangles: above obvhs's 4000-primitive threshold for splitting
    /// its PLOC search into per-thread chunks.
    #[test]
    fn the_tree_is_the_same_whatever_the_thread_count() {
        let prims = bumpy_torus(316, 158);
        let build = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| WideBvh::build(&prims))
        };
        let key = |w: &WideBvh| {
            let nodes: Vec<(Vec<u32>, [u32; 8])> = w
                .nodes
                .iter()
                .map(|n| (n.bounds.iter().flatten().map(|f| f.to_bits()).collect(), n.child))
                .collect();
            let tris: Vec<[u32; 4]> = w.tris.iter().map(|t| t.ids).collect();
            (nodes, tris)
        };
        let one = key(&build(1));
        assert!(one.0.len() > 1000, "{} nodes", one.0.len());
        for threads in [2, 3, 8] {
            assert!(key(&build(threads)) == one, "the tree differs with {threads} threads");
        }
    }

    /// `RayPre::new_avx2` gives `RayPre::new`'s bits for every sign pattern
    /// and tie of the direction (zeros, negative zeros, tiny, NaN, infinite).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_ray_setup_matches_the_portable_one() {
        if !has_avx2() {
            return;
        }
        let vals = [0.0f32, -0.0, 1e-31, -1e-31, 1e-30, 0.3, -0.3, 1.0, -3.7, f32::NAN, f32::INFINITY];
        let key = |r: &RayPre| {
            let (k, s) = r.shear.axes();
            (
                k,
                s.map(f32::to_bits),
                r.rdir.map(f32::to_bits),
                [0, 1, 2].map(|a| r.near(a)),
                r.o().map(f32::to_bits),
            )
        };
        for &x in &vals {
            for &y in &vals {
                for &z in &vals {
                    let ray =
                        Ray { o: Vec3::new(0.5, -2.0, 7.0), d: Vec3::new(x, y, z), tmin: 0.0, tmax: 1.0 };
                    // SAFETY: checked above.
                    let v = unsafe { RayPre::new_avx2(&ray) };
                    assert_eq!(key(&v), key(&RayPre::new(&ray)), "{:?}", ray.d);
                }
            }
        }
    }

    /// A xorshift64 stream of floats in [-1, 1) (24-bit steps) for the
    /// randomised kernel tests; `seed` must not be 0.
    fn signed_unit_rng(mut seed: u64) -> impl FnMut() -> f32 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        }
    }

    /// A node and a ray for the node-test tests, case `round`: `kids`
    /// random child boxes (some flat, some with the origin on a plane),
    /// the rest empty, all moved by `shift`; every third direction made of
    /// zeros, negative zeros, tiny and plain components, and one of four
    /// `tmin`/`tmax` cuts. Returns the node, its child count and the ray.
    fn random_node_case(rnd: &mut impl FnMut() -> f32, round: usize, shift: f32) -> (Node8, usize, Ray) {
        let dirs = [0.0f32, -0.0, 0.7, -0.7, 1e-31, -2.0];
        let o = Vec3::new(rnd(), rnd(), rnd()) + Vec3::splat(shift);
        let mut n = EMPTY_NODE;
        let kids = 1 + round % 8;
        for i in 0..kids {
            for a in 0..3 {
                let (p, q) = (2.0 * rnd() + shift, 2.0 * rnd() + shift);
                let (mut lo, mut hi) = (p.min(q), p.max(q));
                match (round + i + a) % 9 {
                    0 => hi = lo,
                    1 => lo = o[a],
                    2 => (lo, hi) = (o[a], o[a]),
                    _ => {}
                }
                n.bounds[2 * a][i] = lo;
                n.bounds[2 * a + 1][i] = hi;
            }
        }
        n.live = n.live_mask();
        let d = if round.is_multiple_of(3) {
            Vec3::new(dirs[round % 6], dirs[(round / 6) % 6], dirs[(round / 36) % 6])
        } else {
            Vec3::new(rnd(), rnd(), rnd())
        };
        let (tmin, tmax) = match round % 4 {
            0 => (0.0, f32::INFINITY),
            1 => (0.0, 0.5),
            2 => (0.3, 2.0),
            _ => (1e-4, 1e4),
        };
        (n, kids, Ray { o, d, tmin, tmax })
    }

    /// `test_node_avx2` (both forms) against `test_node_portable`: the same
    /// mask, and the same entry distances on hit lanes (up to the sign of
    /// an exact zero, which no comparison sees), over random boxes, empty
    /// lanes, flat boxes, boxes with the origin on a plane, every sign of
    /// the direction (zeros, negative zeros) and `tmin`/`tmax` cuts.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_node_test_matches_the_portable_one() {
        if !has_avx2() {
            return;
        }
        let mut rnd = signed_unit_rng(0x2545_f491_4f6c_dd1d);
        let (mut hits, mut lanes) = (0, 0);
        for round in 0..3000 {
            let (n, kids, ray) = random_node_case(&mut rnd, round, 0.0);
            let tmax = ray.tmax;
            let mut r = RayPre::new(&ray);
            r.row = NodeRay::scalars::<true>(&r);
            let mut want = [0.0f32; 8];
            let m = test_node_portable(&n, &r, tmax, &mut want);
            // Every way of making the operands, in both slab forms
            // (`loaded` is the folded form's).
            for (fold, how) in [(true, 0), (true, 1), (true, 2), (false, 0), (false, 1)] {
                let mut got = [0.0f32; 8];
                // SAFETY: checked above.
                let g = unsafe {
                    let p = match (fold, how) {
                        (true, 0) => NodeRay::plain::<true>(&r),
                        (true, 1) => NodeRay::pinned::<true>(&r),
                        (true, _) => NodeRay::loaded(&r),
                        (false, 0) => NodeRay::plain::<false>(&r),
                        (false, _) => NodeRay::pinned::<false>(&r),
                    };
                    if fold {
                        test_node_pre_avx2::<true>(&n, &p, tmax, &mut got)
                    } else {
                        test_node_pre_avx2::<false>(&n, &p, tmax, &mut got)
                    }
                };
                assert_eq!(g, m, "round {round} fold {fold} operands {how}: {n:?}");
                for i in Bits(m) {
                    assert_eq!((got[i] + 0.0).to_bits(), (want[i] + 0.0).to_bits(), "round {round} lane {i}");
                }
            }
            // The sign-chosen rows (the closest-hit kernel's form).
            let mut got = [0.0f32; 8];
            // SAFETY: checked above.
            let g = unsafe {
                test_node_rows_avx2(&n, &NodeRay::loaded(&r), &pin_rows(node_rows(&r)), tmax, &mut got)
            };
            assert_eq!(g, m, "round {round} sign-chosen rows: {n:?}");
            for i in Bits(m) {
                assert_eq!((got[i] + 0.0).to_bits(), (want[i] + 0.0).to_bits(), "round {round} lane {i}");
            }
            hits += m.count_ones();
            lanes += kids;
        }
        assert!(hits as usize > lanes / 10 && (hits as usize) < lanes, "{hits} of {lanes} lanes hit");
    }

    /// Both node tests against the exact slab test in f64 of the ray's own
    /// direction: conservative (every child the ray meets within
    /// `[tmin, tmax]` is in the mask, with an entry distance no later than
    /// the exact one up to Ize's relative error), and tight (few children
    /// it does not meet); over random boxes, empty lanes, flat boxes, boxes
    /// with the origin on a plane, every sign of the direction (zeros,
    /// negative zeros, tiny), far origins and `tmin`/`tmax` cuts. Lanes
    /// whose answer depends on a zero direction with the origin exactly on
    /// a plane are not checked.
    #[test]
    fn the_node_tests_are_conservative_and_tight() {
        let mut rnd = signed_unit_rng(0x2545_f491_4f6c_dd1d);
        let (mut hits, mut lanes, mut loose) = (0, 0, [0u32; 3]);
        for round in 0..6000 {
            let shift = if round % 5 == 4 { 1000.0 } else { 0.0 };
            let (n, kids, ray) = random_node_case(&mut rnd, round, shift);
            let Ray { o, d, tmin, tmax } = ray;
            let mut results = vec![];
            let r = RayPre::new(&ray);
            let mut tn = [0.0f32; 8];
            results.push((test_node_portable(&n, &r, tmax, &mut tn), tn));
            #[cfg(target_arch = "x86_64")]
            if has_avx2() {
                // SAFETY: checked.
                let r = unsafe { RayPre::new_avx2(&ray) };
                // SAFETY: checked.
                results.push((unsafe { test_node_avx2::<true>(&n, &r, tmax, &mut tn) }, tn));
                let mut r = r;
                r.row = NodeRay::scalars::<true>(&r);
                // SAFETY: checked.
                let p = (unsafe { NodeRay::loaded(&r) }, node_rows(&r));
                // SAFETY: checked.
                results.push((unsafe { test_node_rows_avx2(&n, &p.0, &p.1, tmax, &mut tn) }, tn));
            }
            for (k, (m, _)) in results.iter().enumerate() {
                assert_eq!(m >> kids, 0, "round {round} test {k}: an empty lane hit");
            }
            for i in 0..kids {
                // (An inverted box, `lo > hi` from the origin cases above, is
                // no box of a tree: the empty lanes' `+inf..-inf` are the only
                // inverted ones there.)
                if n.live >> i & 1 == 0 {
                    continue;
                }
                // The exact interval through the box grown by `grow` times
                // each axis's largest coordinate magnitude, or `None` where
                // it is undetermined.
                let exact = |grow: f64| {
                    let (mut t0, mut t1, mut big) = (tmin as f64, tmax as f64, 0.0f64);
                    for a in 0..3 {
                        let (lo, hi) = (n.bounds[2 * a][i] as f64, n.bounds[2 * a + 1][i] as f64);
                        let (oa, da) = (o[a] as f64, d[a] as f64);
                        let g = grow * oa.abs().max(lo.abs()).max(hi.abs());
                        let (lo, hi) = (lo - g, hi + g);
                        if da == 0.0 {
                            if oa == lo || oa == hi {
                                return None;
                            }
                            if oa < lo || oa > hi {
                                (t0, t1) = (f64::INFINITY, f64::NEG_INFINITY);
                            }
                            continue;
                        }
                        let (p, q) = ((lo - oa) / da, (hi - oa) / da);
                        t0 = t0.max(p.min(q));
                        t1 = t1.min(p.max(q));
                        big = big.max(p.abs().max(q.abs()).min(1e30));
                    }
                    Some((t0, t1, big))
                };
                // Tight: a reported child meets the box grown by a few ulps
                // of its coordinates (room for an FMA form's `o * rdir`
                // bounds, which move each plane by about one ulp of the
                // origin); not for a
                // direction of zeros and tiny components, which the clamped
                // reciprocals (1e30) do not stop at any `tmax`.
                if d.abs().max_element() > 1e-20
                    && let Some((t0, t1, _)) = exact(4.0 * f32::EPSILON as f64)
                {
                    for (k, (m, _)) in results.iter().enumerate() {
                        let got = m >> i & 1 == 1;
                        assert!(
                            !got || t0 <= t1 + 1e-6 * t1.abs() + 1e-30,
                            "round {round} lane {i} test {k}: hit, but misses [{t0}, {t1}] {n:?} {ray:?}"
                        );
                    }
                }
                let Some((t0, t1, big)) = exact(0.0) else { continue };
                let meets = t0 <= t1;
                for (k, (m, tn)) in results.iter().enumerate() {
                    let got = m >> i & 1 == 1;
                    assert!(
                        !meets || got,
                        "round {round} lane {i} test {k}: missed [{t0}, {t1}] {n:?} {ray:?}"
                    );
                    if meets {
                        let tol = 1e-6 * big.max(t0.abs()) + 1e-30;
                        assert!(
                            tn[i] as f64 <= t0 + tol,
                            "round {round} lane {i} test {k}: entry {} > {t0}",
                            tn[i]
                        );
                    }
                    loose[k] += (got && !meets) as u32;
                }
                hits += meets as u32;
                lanes += 1;
            }
        }
        assert!(hits > lanes / 10 && hits < lanes, "{hits} of {lanes} lanes hit");
        // Children reported that the exact test misses (all within the
        // grown boxes above): a small share.
        assert!(loose.iter().all(|&l| l < lanes / 100), "{loose:?} loose of {lanes} lanes");
    }

    /// `tri4_lanes` per lane against `intersect_triangle`: a lane without a
    /// zero edge function hits iff the scalar test does, with the same `t`
    /// and barycentric bits; over random triangles, degenerate ones (a
    /// repeated vertex, collinear), unused NaN lanes, rays at vertices and
    /// edge midpoints, axis-aligned rays with negative zeros, and `tmax`
    /// exactly at the hit (excluded) or just past it.
    #[test]
    fn four_triangle_lanes_match_the_scalar_test() {
        let mut rnd = signed_unit_rng(0x9e37_79b9_7f4a_7c15);
        let (mut checked, mut hits, mut zero_lanes) = (0, 0, 0);
        for round in 0..4000 {
            let mut tris: Vec<[Vec3; 3]> =
                (0..4).map(|_| std::array::from_fn(|_| Vec3::new(rnd(), rnd(), rnd()))).collect();
            match round % 5 {
                1 => tris[1][2] = tris[1][0],
                2 => tris[2][2] = 0.5 * (tris[2][0] + tris[2][1]),
                _ => {}
            }
            let used = 4 - (round % 4 == 3) as usize;
            let mut b = Tri4 { p: [[[f32::NAN; 4]; 3]; 3], ids: [u32::MAX; 4] };
            for (lane, t) in tris.iter().enumerate().take(used) {
                for (k, v) in t.iter().enumerate() {
                    for a in 0..3 {
                        b.p[k][a][lane] = v[a];
                    }
                }
                b.ids[lane] = lane as u32;
            }
            let o = 3.0 * Vec3::new(rnd(), rnd(), rnd());
            let k = round % 4;
            let target = match round % 6 {
                0 => tris[k][round % 3],
                1 => 0.5 * (tris[k][0] + tris[k][(round % 2) + 1]),
                2 => (tris[k][0] + tris[k][1] + tris[k][2]) / 3.0,
                _ => Vec3::new(rnd(), rnd(), rnd()),
            };
            let mut d = target - o;
            if round % 7 == 0 {
                // Axis-aligned, with negative zeros.
                let a = round % 3;
                d = Vec3::splat(-0.0);
                d[a] = if round % 2 == 0 { 1.0 } else { -1.0 };
            }
            let mut ray = Ray::new(o, d, 0.0, f32::INFINITY);
            // A `tmax` on a hit of the scalar test: excluded, then included
            // by the next float up.
            let first = (0..used).find_map(|i| intersect_triangle(&ray, &RayShear::new(&ray), &tris[i]));
            let tmaxes = match first {
                Some((t, _)) => vec![f32::INFINITY, t, t.next_up()],
                None => vec![f32::INFINITY, 1.0],
            };
            for tmax in tmaxes {
                ray.tmax = tmax;
                let r = RayPre::new(&ray);
                let (mask, t, b1, b2, zmask) = tri4_lanes(&b, &r, tmax);
                for lane in 0..4 {
                    if zmask & (1 << lane) != 0 {
                        zero_lanes += 1;
                        continue;
                    }
                    let want =
                        if lane < used { intersect_triangle(&ray, &r.shear, &tris[lane]) } else { None };
                    let got = (mask & (1 << lane) != 0).then(|| (t[lane], Vec2::new(b1[lane], b2[lane])));
                    let bits = |h: Option<(f32, Vec2)>| {
                        h.map(|(t, uv)| (t.to_bits(), uv.x.to_bits(), uv.y.to_bits()))
                    };
                    assert_eq!(bits(got), bits(want), "round {round} lane {lane} tmax {tmax}");
                    checked += 1;
                    hits += want.is_some() as usize;
                }
            }
        }
        assert!(hits > checked / 20, "{hits} hits of {checked}");
        assert!(zero_lanes > 0, "no lane took the scalar path");
    }

    /// The AVX-512, AVX2-only and portable paths (single rays, packets,
    /// packet leaves one ray at a time or 16 rays per triangle) return the
    /// same hits, on rays aimed exactly at vertices and edge midpoints from
    /// outside and from inside the tube.
    #[test]
    fn every_simd_level_gives_the_same_hits() {
        let prims = bumpy_torus(120, 60);
        let full = WideBvh::build(&prims);
        let mut avx2 = WideBvh::build(&prims);
        avx2.avx512 = false;
        let mut portable = WideBvh::build(&prims);
        (portable.avx512, portable.avx2) = (false, false);
        let mut rays = Vec::new();
        for (k, w) in prims.windows(8).enumerate().step_by(37) {
            let o = if k % 2 == 0 { Vec3::new(0.0, 2.2, 2.6) } else { Vec3::new(1.0, 0.0, 0.0) };
            for p in w {
                let Primitive::Triangle(p) = *p else { unreachable!() };
                rays.push(Ray::new(o, p[1] - o, 0.0, f32::INFINITY));
                rays.push(Ray::new(o, 0.5 * (p[1] + p[2]) - o, 0.0, 1e4));
            }
        }
        let mut hits = 0;
        for c in rays.chunks(PACKET) {
            let want: Vec<Option<Hit>> = c.iter().map(|r| full.intersect(r)).collect();
            let occ: Vec<bool> = c.iter().map(|r| full.occluded(r)).collect();
            for w in [&full, &avx2, &portable] {
                let mut got = [None; PACKET];
                w.intersect_packet(c, &mut got[..c.len()]);
                assert_eq!(got[..c.len()], want[..]);
                let mut got_occ = [false; PACKET];
                w.occluded_packet(c, &mut got_occ[..c.len()]);
                assert_eq!(got_occ[..c.len()], occ[..]);
                for (r, h) in c.iter().zip(&want) {
                    assert_eq!(w.intersect(r), *h, "{r:?}");
                }
            }
            hits += want.iter().filter(|h| h.is_some()).count();
        }
        assert!(hits > rays.len() / 2, "rays should hit: {hits} of {}", rays.len());
    }
}
