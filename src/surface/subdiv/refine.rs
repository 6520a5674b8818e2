//! Uniform refinement of one [`Level`] into the next (OpenSubdiv's
//! `Vtr::Refinement`, `QuadRefinement`, `TriRefinement`): the split only,
//! no weights. Quads split every n-gon into n quads (Catmull-Clark,
//! bilinear); triangles split into 4 (Loop).
//!
//! Child numbering is OpenSubdiv's default (`orderVerticesFromFacesFirst =
//! false`): vertex children keep their parent's index, then one vertex per
//! face (quads only), then one per edge. Child edges: first those inside each
//! face, then the two halves of each edge. Child faces are consecutive per
//! parent face, one per corner. Every relation is also ordered as `Vtr`
//! orders it, so that masks and limit tangents start at the same neighbour.
//! The child's sharpness decays here (uniform or Chaikin) and its vertex
//! rules are reclassified.
//!
//! The counts of a uniform split are known, so every child offset table is
//! in closed form and every table is written in parallel over chunks of
//! parent faces, edges or vertices. [`refine_level_with`] can build a
//! minimal child instead (face → vertices, tags and sharpness), as
//! OpenSubdiv does for the last level.

// Index loops mirror Vtr's so each step can be checked against it.
#![allow(clippy::needless_range_loop, clippy::explicit_counter_loop)]

use super::crease::{self, CreaseMethod, Rule, SHARPNESS_INFINITE};
use super::topology::{ETag, Level, VTag, huge_capacity, zeroed_vec};
use rayon::prelude::*;

/// How faces are split.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// Each n-gon → n quads around a face point.
    Quads,
    /// Each triangle → 4 triangles.
    Tris,
}

/// Index arithmetic of a uniform refinement from `parent` (all maps are
/// affine because every component has children).
#[derive(Clone, Copy, Debug)]
pub struct ChildIndex {
    pub split: Split,
    pub nv: u32,
    pub nf: u32,
    /// First child vertex of an edge.
    pub first_edge_vert: u32,
    /// First child edge of an edge.
    pub first_edge_edge: u32,
}

impl ChildIndex {
    pub fn new(parent: &Level, split: Split) -> Self {
        let nv = parent.num_vertices as u32;
        let nf = parent.num_faces() as u32;
        match split {
            Split::Quads => ChildIndex {
                split,
                nv,
                nf,
                first_edge_vert: nv + nf,
                first_edge_edge: parent.face_verts.len() as u32,
            },
            Split::Tris => ChildIndex { split, nv, nf, first_edge_vert: nv, first_edge_edge: 3 * nf },
        }
    }
    /// Child vertex of face `f` (quads only).
    #[inline]
    pub fn face_vert(&self, f: usize) -> u32 {
        self.nv + f as u32
    }
    #[inline]
    pub fn edge_vert(&self, e: usize) -> u32 {
        self.first_edge_vert + e as u32
    }
    #[inline]
    pub fn edge_edge(&self, e: usize, j: usize) -> u32 {
        self.first_edge_edge + 2 * e as u32 + j as u32
    }
}

/// Parent items (faces, edges or vertices) per parallel task.
const CHUNK: usize = 1 << 14;

/// Task boundaries over `n` items: 0, CHUNK, 2·CHUNK, …, n.
fn chunk_bounds(n: usize) -> Vec<usize> {
    let mut b: Vec<usize> = (0..n).step_by(CHUNK).collect();
    b.push(n);
    b
}

/// Splits `s` into one piece per task: task `k` gets
/// `s[at(bounds[k]) - at(bounds[0]) .. at(bounds[k + 1]) - at(bounds[0])]`.
/// `at` maps an item to the position of its first output and must be
/// monotone, with `at(last) - at(first) == s.len()`.
fn pieces<'a, T>(mut s: &'a mut [T], bounds: &[usize], at: impl Fn(usize) -> usize) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    let mut prev = at(bounds[0]);
    for &b in &bounds[1..] {
        let next = at(b);
        let (head, tail) = std::mem::take(&mut s).split_at_mut(next - prev);
        out.push(head);
        s = tail;
        prev = next;
    }
    debug_assert!(s.is_empty());
    out
}

/// Fills two arrays laid out alike (a relation's members and their local
/// indices), one parallel task per chunk of `bounds`: `item(i, a, b)`
/// writes item `i`'s own spans `a[at(i)..at(i + 1)]` and `b[..]`, indexed
/// from 0. `at` is as for [`pieces`], and is also called at `bounds`' end.
fn fill_spans<A: Send, B: Send>(
    a: &mut [A],
    b: &mut [B],
    bounds: &[usize],
    at: impl Fn(usize) -> usize + Sync,
    item: impl Fn(usize, &mut [A], &mut [B]) + Sync,
) {
    pieces(a, bounds, &at).into_par_iter().zip(pieces(b, bounds, &at)).enumerate().for_each(|(k, (a, b))| {
        let o0 = at(bounds[k]);
        let mut start = 0;
        for i in bounds[k]..bounds[k + 1] {
            let end = at(i + 1) - o0;
            item(i, &mut a[start..end], &mut b[start..end]);
            start = end;
        }
    });
}

/// Collects a parallel iterator into a Vec that asks for huge pages (see
/// [`huge_capacity`]).
trait CollectHuge: IndexedParallelIterator {
    fn collect_huge(self) -> Vec<Self::Item> {
        let mut v = huge_capacity(self.len());
        self.collect_into_vec(&mut v);
        v
    }
}
impl<I: IndexedParallelIterator> CollectHuge for I {}

/// Face → vertices and face → edges (both `face_size` per child face) and
/// edge → vertices of a child level.
type FaceRelations = (Vec<u32>, Vec<u32>, Vec<[u32; 2]>);
/// A variable-size relation: offsets, members, local indices.
type Relation<L> = (Vec<u32>, Vec<u32>, Vec<L>);

/// Refines `parent` once. Returns the child level with full topology, tags
/// and decayed sharpness.
pub fn refine_level(parent: &Level, split: Split, method: CreaseMethod) -> Level {
    refine_level_with(parent, split, method, true)
}

/// [`refine_level`], or with `full` false a [`Level::minimal`] child: face →
/// vertices, tags and sharpness only (OpenSubdiv's minimal topology of the
/// last level), which is all that interpolating vertex data into it needs.
pub fn refine_level_with(parent: &Level, split: Split, method: CreaseMethod, full: bool) -> Level {
    assert!(!parent.minimal, "a minimal level cannot be refined (Refiner rebuilds it in full)");
    let ci = ChildIndex::new(parent, split);
    let mut child = match split {
        Split::Quads => refine_quads(parent, &ci, full),
        Split::Tris => refine_tris(parent, &ci, full),
    };
    propagate_tags(parent, &mut child, &ci);
    subdivide_sharpness(parent, &mut child, &ci, method);
    child.max_edge_faces = parent.max_edge_faces.max(2);
    if !full {
        child.minimal = true;
        return child;
    }
    let c = &child;
    child.max_valence = (0..c.num_vertices)
        .into_par_iter()
        .map(|v| {
            let a = c.vert_edge_offsets[v + 1] - c.vert_edge_offsets[v];
            let b = c.vert_face_offsets[v + 1] - c.vert_face_offsets[v];
            a.max(b) as usize
        })
        .max()
        .unwrap_or(0);
    child
}

/// Builds the four relations of a child level in parallel (each closure is
/// itself parallel) and assembles them; with `full` false only `faces` runs
/// (and leaves face → edges and edge → vertices empty). Tags and sharpness
/// are left empty.
fn assemble(
    num_vertices: usize,
    face_size: u32,
    full: bool,
    faces: impl FnOnce() -> FaceRelations + Send,
    edge_faces: impl FnOnce() -> Relation<u16> + Send,
    vert_faces: impl FnOnce() -> Relation<u16> + Send,
    vert_edges: impl FnOnce() -> Relation<u8> + Send,
) -> Level {
    let (
        ((face_verts, face_edges, edge_verts), (edge_face_offsets, edge_faces, edge_face_local)),
        ((vert_face_offsets, vert_faces, vert_face_local), (vert_edge_offsets, vert_edges, vert_edge_local)),
    ) = if full {
        rayon::join(|| rayon::join(faces, edge_faces), || rayon::join(vert_faces, vert_edges))
    } else {
        ((faces(), Default::default()), Default::default())
    };
    let num_faces = face_verts.len() as u32 / face_size;
    let face_offsets: Vec<u32> = (0..num_faces + 1).into_par_iter().map(|i| face_size * i).collect_huge();
    Level {
        num_vertices,
        face_offsets,
        face_verts,
        face_edges,
        edge_verts,
        edge_face_offsets,
        edge_faces,
        edge_face_local,
        vert_face_offsets,
        vert_faces,
        vert_face_local,
        vert_edge_offsets,
        vert_edges,
        vert_edge_local,
        ..Default::default()
    }
}

/// The two halves of each parent edge: child edges `first_edge_edge + 2e + j`
/// run from the edge's child vertex to its end `j`.
fn fill_edge_halves(p: &Level, ci: &ChildIndex, halves: &mut [[u32; 2]]) {
    halves.par_chunks_mut(2 * CHUNK).enumerate().for_each(|(k, out)| {
        for (i, pair) in out.chunks_exact_mut(2).enumerate() {
            let e = k * CHUNK + i;
            let [a, b] = p.edge_verts[e];
            let ev = ci.edge_vert(e);
            pair[0] = [ev, a];
            pair[1] = [ev, b];
        }
    });
}

/// Vertex children keep their parent's faces (as the child face at the
/// same corner) and edges (as the half at this end); `to_face` maps (parent
/// face, corner) to the child face and its corner.
fn vertex_children_faces(
    p: &Level,
    vb: &[usize],
    vf: &mut [u32],
    vl: &mut [u16],
    to_face: impl Fn(u32, u16) -> (u32, u16) + Sync,
) {
    let vfo = &p.vert_face_offsets;
    let at = |v: usize| vfo[v] as usize;
    fill_spans(vf, vl, vb, at, |v, vf, vl| {
        for (o, (&f, &l)) in p.vertex_faces(v).iter().zip(p.vertex_face_locals(v)).enumerate() {
            (vf[o], vl[o]) = to_face(f, l);
        }
    });
}

fn vertex_children_edges(p: &Level, ci: &ChildIndex, vb: &[usize], ve: &mut [u32], vl: &mut [u8]) {
    let veo = &p.vert_edge_offsets;
    let at = |v: usize| veo[v] as usize;
    fill_spans(ve, vl, vb, at, |v, ve, vl| {
        for (o, (&e, &l)) in p.vertex_edges(v).iter().zip(p.vertex_edge_locals(v)).enumerate() {
            ve[o] = ci.edge_edge(e as usize, l as usize);
            vl[o] = 1;
        }
    });
}

/// Edge → faces of a child level whose first `n_inner` edges lie inside
/// parent faces (two child faces each, written by `inner` into its two
/// slices) and whose other edges are the halves of the parent edges (as
/// many faces as their parent edge). For the face at `(f, k)` of parent edge
/// `e`, half `j` goes to the child face `to_face(f, k, face size,
/// child_of_edge, corner)` returns, with its local edge index; `corner` is
/// the corner of `f` whose child face holds half `j`.
fn edge_faces_of_children(
    p: &Level,
    n_inner: usize,
    eb: &[usize],
    inner: impl FnOnce(&mut [u32], &mut [u16]) + Send,
    to_face: impl Fn(usize, usize, usize, usize, usize) -> (u32, u16) + Sync,
) -> Relation<u16> {
    let efo = &p.edge_face_offsets;
    let ne = p.num_edges();
    let edge_face_offsets: Vec<u32> = (0..n_inner + 2 * ne + 1)
        .into_par_iter()
        .map(|i| {
            if i <= n_inner {
                2 * i as u32
            } else {
                let (e, j) = ((i - n_inner) / 2, (i - n_inner) % 2);
                let mut o = 2 * n_inner as u32 + 2 * efo[e];
                if j == 1 {
                    o += efo[e + 1] - efo[e];
                }
                o
            }
        })
        .collect_huge();
    let total = 2 * n_inner + 2 * efo[ne] as usize;
    let mut edge_faces = zeroed_vec::<u32>(total);
    let mut edge_face_local = zeroed_vec::<u16>(total);
    let (ef_in, ef_half) = edge_faces.split_at_mut(2 * n_inner);
    let (el_in, el_half) = edge_face_local.split_at_mut(2 * n_inner);
    let halves = || {
        let at = |e: usize| 2 * efo[e] as usize;
        fill_spans(ef_half, el_half, eb, at, |e, efs, els| {
            let ev = p.edge_verts[e];
            let pf = p.edge_faces(e);
            for j in 0..2 {
                for (i, (&f, &k)) in pf.iter().zip(p.edge_face_locals(e)).enumerate() {
                    let (f, k) = (f as usize, k as usize);
                    let fv = p.face_vertices(f);
                    let child_of_edge = if ev[0] == ev[1] { j } else { (fv[k] != ev[j]) as usize };
                    let mut corner = k + child_of_edge;
                    if corner == fv.len() {
                        corner = 0;
                    }
                    let o = j * pf.len() + i;
                    (efs[o], els[o]) = to_face(f, k, fv.len(), child_of_edge, corner);
                }
            }
        })
    };
    rayon::join(|| inner(ef_in, el_in), halves);
    (edge_face_offsets, edge_faces, edge_face_local)
}

// Every child offset table below is in closed form from the parent's (the
// counts of a uniform split are known), so no table needs a serial prefix sum.

fn refine_quads(p: &Level, ci: &ChildIndex, full: bool) -> Level {
    let nv = p.num_vertices;
    let nf = p.num_faces();
    let ne = p.num_edges();
    let nfv = p.face_verts.len();
    let cnv = nv + nf + ne;
    let cnf = nfv;
    let cne = nfv + 2 * ne;
    let fo = &p.face_offsets;
    let efo = &p.edge_face_offsets;
    let vfo = &p.vert_face_offsets;
    let veo = &p.vert_edge_offsets;
    let (fb, eb, vb) = (chunk_bounds(nf), chunk_bounds(ne), chunk_bounds(nv));

    // Faces: child face `fo[f] + j` is the quad at corner j of face f
    let faces = || {
        let mut face_verts = zeroed_vec::<u32>(4 * cnf);
        let mut face_edges = zeroed_vec::<u32>(if full { 4 * cnf } else { 0 });
        let mut edge_verts = zeroed_vec::<[u32; 2]>(if full { cne } else { 0 });
        let (inner, halves) = edge_verts.split_at_mut(if full { nfv } else { 0 });
        let by_face = || {
            let at4 = |f: usize| 4 * fo[f] as usize;
            let full_at = |f: usize, k: usize| if full { k * fo[f] as usize } else { 0 };
            pieces(&mut face_verts, &fb, at4)
                .into_par_iter()
                .zip(pieces(&mut face_edges, &fb, |f| full_at(f, 4)))
                .zip(pieces(inner, &fb, |f| full_at(f, 1)))
                .enumerate()
                .for_each(|(k, ((fvs, fes), evs))| {
                    let o0 = fo[fb[k]] as usize;
                    for f in fb[k]..fb[k + 1] {
                        let base = fo[f] as usize;
                        let fv = p.face_vertices(f);
                        let fe = p.face_edges(f);
                        let n = fv.len();
                        let cf = ci.face_vert(f);
                        for j in 0..n {
                            let jp = if j > 0 { j - 1 } else { n - 1 };
                            let c = 4 * (base - o0 + j);
                            let v = fv[j];
                            let e_prev = ci.edge_vert(fe[jp] as usize);
                            let e_next = ci.edge_vert(fe[j] as usize);
                            // Child edges along the two parent edges at corner j
                            let pe = p.edge_verts[fe[jp] as usize];
                            let ne_ = p.edge_verts[fe[j] as usize];
                            let in_prev = if pe[0] != pe[1] { (pe[0] != v) as usize } else { 1 };
                            let in_next = if ne_[0] != ne_[1] { (ne_[0] != v) as usize } else { 0 };
                            let ce_prev = ci.edge_edge(fe[jp] as usize, in_prev);
                            let ce_next = ci.edge_edge(fe[j] as usize, in_next);
                            let perp_prev = (base + jp) as u32;
                            let perp_next = (base + j) as u32;
                            if n == 4 {
                                fvs[c + j] = v;
                                fvs[c + (j + 1) % 4] = e_next;
                                fvs[c + (j + 2) % 4] = cf;
                                fvs[c + (j + 3) % 4] = e_prev;
                            } else {
                                fvs[c..c + 4].copy_from_slice(&[v, e_next, cf, e_prev]);
                            }
                            if !full {
                                continue;
                            }
                            if n == 4 {
                                fes[c + j] = ce_next;
                                fes[c + (j + 1) % 4] = perp_next;
                                fes[c + (j + 2) % 4] = perp_prev;
                                fes[c + (j + 3) % 4] = ce_prev;
                            } else {
                                fes[c..c + 4].copy_from_slice(&[ce_next, perp_next, perp_prev, ce_prev]);
                            }
                            evs[base - o0 + j] = [cf, e_next];
                        }
                    }
                })
        };
        rayon::join(by_face, || fill_edge_halves(p, ci, halves));
        (face_verts, face_edges, edge_verts)
    };

    // Edge → faces: inner edges have 2 faces, halves as many as their parent
    let edge_faces_fn = || {
        edge_faces_of_children(
            p,
            nfv,
            &eb,
            |ef_in, el_in| {
                let at = |f: usize| 2 * fo[f] as usize;
                fill_spans(ef_in, el_in, &fb, at, |f, efs, els| {
                    let base = fo[f] as usize;
                    let n = p.face_size(f);
                    for j in 0..n {
                        let jn = if j + 1 < n { j + 1 } else { 0 };
                        let o = 2 * j;
                        efs[o] = (base + j) as u32;
                        els[o] = if n == 4 { jn as u16 } else { 1 };
                        efs[o + 1] = (base + jn) as u32;
                        els[o + 1] = if n == 4 { ((jn + 2) & 3) as u16 } else { 2 };
                    }
                })
            },
            |f, k, n, child_of_edge, cif| {
                let local = if n == 4 {
                    k as u16
                } else if child_of_edge == 1 {
                    3
                } else {
                    0
                };
                (fo[f] + cif as u32, local)
            },
        )
    };

    // Vertex → faces: vertex children, then face children, then edge children
    let vert_faces_fn = || {
        let (v_end, f_end) = (vfo[nv], vfo[nv] + nfv as u32);
        let vert_face_offsets: Vec<u32> = (0..cnv + 1)
            .into_par_iter()
            .map(|i| {
                if i <= nv {
                    vfo[i]
                } else if i <= nv + nf {
                    v_end + fo[i - nv]
                } else {
                    f_end + 2 * efo[i - nv - nf]
                }
            })
            .collect_huge();
        let total = f_end as usize + 2 * efo[ne] as usize;
        let mut vert_faces = zeroed_vec::<u32>(total);
        let mut vert_face_local = zeroed_vec::<u16>(total);
        let (vf_v, rest) = vert_faces.split_at_mut(v_end as usize);
        let (vf_f, vf_e) = rest.split_at_mut(nfv);
        let (vl_v, rest) = vert_face_local.split_at_mut(v_end as usize);
        let (vl_f, vl_e) = rest.split_at_mut(nfv);
        let of_vertices = || {
            vertex_children_faces(p, &vb, vf_v, vl_v, |f, k| {
                let n = p.face_size(f as usize);
                (fo[f as usize] + k as u32, if n == 4 { k } else { 0 })
            })
        };
        let of_faces = || {
            let at = |f: usize| fo[f] as usize;
            fill_spans(vf_f, vl_f, &fb, at, |f, vfs, vls| {
                let n = p.face_size(f);
                for j in 0..n {
                    vfs[j] = fo[f] + j as u32;
                    vls[j] = if n == 4 { ((j + 2) & 3) as u16 } else { 2 };
                }
            })
        };
        let of_edges = || {
            let at = |e: usize| 2 * efo[e] as usize;
            fill_spans(vf_e, vl_e, &eb, at, |e, vfs, vls| {
                for (i, (&f, &k)) in p.edge_faces(e).iter().zip(p.edge_face_locals(e)).enumerate() {
                    let n = p.face_size(f as usize);
                    let k = k as usize;
                    let k1 = if k + 1 == n { 0 } else { k + 1 };
                    let o = 2 * i;
                    vfs[o] = fo[f as usize] + k1 as u32;
                    vls[o] = if n == 4 { k as u16 } else { 3 };
                    vfs[o + 1] = fo[f as usize] + k as u32;
                    vls[o + 1] = if n == 4 { k1 as u16 } else { 1 };
                }
            })
        };
        rayon::join(of_vertices, || rayon::join(of_faces, of_edges));
        (vert_face_offsets, vert_faces, vert_face_local)
    };

    // Vertex → edges
    let vert_edges_fn = || {
        let (v_end, f_end) = (veo[nv], veo[nv] + nfv as u32);
        let vert_edge_offsets: Vec<u32> = (0..cnv + 1)
            .into_par_iter()
            .map(|i| {
                if i <= nv {
                    veo[i]
                } else if i <= nv + nf {
                    v_end + fo[i - nv]
                } else {
                    let e = i - nv - nf;
                    f_end + 2 * e as u32 + efo[e]
                }
            })
            .collect_huge();
        let total = f_end as usize + 2 * ne + efo[ne] as usize;
        let mut vert_edges = zeroed_vec::<u32>(total);
        let mut vert_edge_local = zeroed_vec::<u8>(total);
        let (ve_v, rest) = vert_edges.split_at_mut(v_end as usize);
        let (ve_f, ve_e) = rest.split_at_mut(nfv);
        let (vl_v, rest) = vert_edge_local.split_at_mut(v_end as usize);
        let (vl_f, vl_e) = rest.split_at_mut(nfv);
        let of_vertices = || vertex_children_edges(p, ci, &vb, ve_v, vl_v);
        // The locals of face children stay 0: the face child is end 0 of its edges
        let of_faces = || {
            let at = |f: usize| fo[f] as usize;
            fill_spans(ve_f, vl_f, &fb, at, |f, es, _| {
                let n = p.face_size(f);
                for j in 0..n {
                    let jl = if j > 0 { j - 1 } else { n - 1 };
                    es[j] = fo[f] + jl as u32;
                }
            })
        };
        let of_edges = || {
            let at = |e: usize| 2 * e + efo[e] as usize;
            fill_spans(ve_e, vl_e, &eb, at, |e, es, ls| {
                let ev = p.edge_verts[e];
                es[0] = ci.edge_edge(e, 0);
                es[1] = ci.edge_edge(e, 1);
                ls[0] = 0;
                ls[1] = 0;
                let mut cnt = 2;
                for (i, (&f, &k)) in p.edge_faces(e).iter().zip(p.edge_face_locals(e)).enumerate() {
                    es[cnt] = fo[f as usize] + k as u32;
                    ls[cnt] = 1;
                    cnt += 1;
                    if i == 0 && cnt == 3 {
                        if ev[0] != ev[1] && p.face_vertices(f as usize)[k as usize] == ev[0] {
                            es.swap(0, 1);
                            ls.swap(0, 1);
                        }
                        es.swap(1, 2);
                        ls.swap(1, 2);
                    }
                }
            })
        };
        rayon::join(of_vertices, || rayon::join(of_faces, of_edges));
        (vert_edge_offsets, vert_edges, vert_edge_local)
    };

    assemble(cnv, 4, full, faces, edge_faces_fn, vert_faces_fn, vert_edges_fn)
}

fn refine_tris(p: &Level, ci: &ChildIndex, full: bool) -> Level {
    let nv = p.num_vertices;
    let nf = p.num_faces();
    let ne = p.num_edges();
    let cnv = nv + ne;
    let cnf = 4 * nf;
    let cne = 3 * nf + 2 * ne;
    let efo = &p.edge_face_offsets;
    let vfo = &p.vert_face_offsets;
    let veo = &p.vert_edge_offsets;
    let (fb, eb, vb) = (chunk_bounds(nf), chunk_bounds(ne), chunk_bounds(nv));

    // Faces: child faces 4f..4f+3 (corners 0, 1, 2, then the middle)
    let faces = || {
        let mut face_verts = zeroed_vec::<u32>(3 * cnf);
        let mut face_edges = zeroed_vec::<u32>(if full { 3 * cnf } else { 0 });
        let mut edge_verts = zeroed_vec::<[u32; 2]>(if full { cne } else { 0 });
        let (inner, halves) = edge_verts.split_at_mut(if full { 3 * nf } else { 0 });
        let by_face = || {
            let full_at = |f: usize, k: usize| if full { k * f } else { 0 };
            pieces(&mut face_verts, &fb, |f| 12 * f)
                .into_par_iter()
                .zip(pieces(&mut face_edges, &fb, |f| full_at(f, 12)))
                .zip(pieces(inner, &fb, |f| full_at(f, 3)))
                .enumerate()
                .for_each(|(k, ((fvs, fes), evs))| {
                    for f in fb[k]..fb[k + 1] {
                        let i = f - fb[k];
                        let fv = p.face_vertices(f);
                        let fe = p.face_edges(f);
                        let ev = [
                            ci.edge_vert(fe[0] as usize),
                            ci.edge_vert(fe[1] as usize),
                            ci.edge_vert(fe[2] as usize),
                        ];
                        let c = 12 * i;
                        fvs[c..c + 12].copy_from_slice(&[
                            fv[0], ev[0], ev[2], ev[0], fv[1], ev[1], ev[2], ev[1], fv[2], ev[1], ev[2],
                            ev[0],
                        ]);
                        if !full {
                            continue;
                        }
                        let mut pe = [[0u32; 2]; 3];
                        for j in 0..3 {
                            let e = fe[j] as usize;
                            let everts = p.edge_verts[e];
                            let rev = (everts[0] != everts[1] && fv[j] != everts[0]) as usize;
                            pe[j] = [ci.edge_edge(e, rev), ci.edge_edge(e, 1 - rev)];
                        }
                        let fce = [3 * f as u32, 3 * f as u32 + 1, 3 * f as u32 + 2];
                        fes[c..c + 12].copy_from_slice(&[
                            pe[0][0], fce[0], pe[2][1], pe[0][1], pe[1][0], fce[1], fce[2], pe[1][1],
                            pe[2][0], fce[2], fce[0], fce[1],
                        ]);
                        evs[3 * i] = [ev[0], ev[2]];
                        evs[3 * i + 1] = [ev[1], ev[0]];
                        evs[3 * i + 2] = [ev[2], ev[1]];
                    }
                })
        };
        rayon::join(by_face, || fill_edge_halves(p, ci, halves));
        (face_verts, face_edges, edge_verts)
    };

    // Edge → faces: inner edges have 2 faces, halves as many as their parent
    let edge_faces_fn = || {
        edge_faces_of_children(
            p,
            3 * nf,
            &eb,
            |ef_in, el_in| {
                ef_in.par_chunks_mut(6 * CHUNK).zip(el_in.par_chunks_mut(6 * CHUNK)).enumerate().for_each(
                    |(k, (efs, els))| {
                        for i in 0..efs.len() / 6 {
                            let f = k * CHUNK + i;
                            for j in 0..3 {
                                let o = 6 * i + 2 * j;
                                efs[o] = (4 * f + j) as u32;
                                els[o] = ((j + 1) % 3) as u16;
                                efs[o + 1] = (4 * f + 3) as u32;
                                els[o + 1] = ((j + 1) % 3) as u16;
                            }
                        }
                    },
                )
            },
            |f, k, _, _, cif| (4 * f as u32 + cif as u32, k as u16),
        )
    };

    // Vertex → faces: vertex children, then edge children
    let vert_faces_fn = || {
        let v_end = vfo[nv];
        let vert_face_offsets: Vec<u32> = (0..cnv + 1)
            .into_par_iter()
            .map(|i| if i <= nv { vfo[i] } else { v_end + 3 * efo[i - nv] })
            .collect_huge();
        let total = v_end as usize + 3 * efo[ne] as usize;
        let mut vert_faces = zeroed_vec::<u32>(total);
        let mut vert_face_local = zeroed_vec::<u16>(total);
        let (vf_v, vf_e) = vert_faces.split_at_mut(v_end as usize);
        let (vl_v, vl_e) = vert_face_local.split_at_mut(v_end as usize);
        let of_vertices = || vertex_children_faces(p, &vb, vf_v, vl_v, |f, k| (4 * f + k as u32, k));
        let of_edges = || {
            let at = |e: usize| 3 * efo[e] as usize;
            fill_spans(vf_e, vl_e, &eb, at, |e, vfs, vls| {
                for (i, (&f, &k)) in p.edge_faces(e).iter().zip(p.edge_face_locals(e)).enumerate() {
                    let k = k as u32;
                    let o = 3 * i;
                    vfs[o] = 4 * f + (k + 1) % 3;
                    vls[o] = k as u16;
                    vfs[o + 1] = 4 * f + 3;
                    vls[o + 1] = ((k + 2) % 3) as u16;
                    vfs[o + 2] = 4 * f + k;
                    vls[o + 2] = ((k + 1) % 3) as u16;
                }
            })
        };
        rayon::join(of_vertices, of_edges);
        (vert_face_offsets, vert_faces, vert_face_local)
    };

    // Vertex → edges
    let vert_edges_fn = || {
        let v_end = veo[nv];
        let vert_edge_offsets: Vec<u32> = (0..cnv + 1)
            .into_par_iter()
            .map(|i| {
                if i <= nv {
                    veo[i]
                } else {
                    let e = i - nv;
                    v_end + 2 * e as u32 + 2 * efo[e]
                }
            })
            .collect_huge();
        let total = v_end as usize + 2 * ne + 2 * efo[ne] as usize;
        let mut vert_edges = zeroed_vec::<u32>(total);
        let mut vert_edge_local = zeroed_vec::<u8>(total);
        let (ve_v, ve_e) = vert_edges.split_at_mut(v_end as usize);
        let (vl_v, vl_e) = vert_edge_local.split_at_mut(v_end as usize);
        let of_vertices = || vertex_children_edges(p, ci, &vb, ve_v, vl_v);
        let of_edges = || {
            let at = |e: usize| 2 * e + 2 * efo[e] as usize;
            fill_spans(ve_e, vl_e, &eb, at, |e, ves, vls| {
                let mut o = 0;
                let ev = p.edge_verts[e];
                let mut ce1 = 0;
                for (i, (&f, &k)) in p.edge_faces(e).iter().zip(p.edge_face_locals(e)).enumerate() {
                    let k = k as u32;
                    if i == 0 {
                        let rev = ev[0] != ev[1] && p.face_vertices(f as usize)[k as usize] != ev[0];
                        let ce0 = ci.edge_edge(e, (!rev) as usize);
                        ce1 = ci.edge_edge(e, rev as usize);
                        ves[o] = ce0;
                        vls[o] = 0;
                        o += 1;
                    }
                    ves[o] = 3 * f + (k + 1) % 3;
                    vls[o] = 1;
                    ves[o + 1] = 3 * f + k;
                    vls[o + 1] = 0;
                    o += 2;
                    if i == 0 {
                        ves[o] = ce1;
                        vls[o] = 0;
                        o += 1;
                    }
                }
            })
        };
        rayon::join(of_vertices, of_edges);
        (vert_edge_offsets, vert_edges, vert_edge_local)
    };

    assemble(cnv, 3, full, faces, edge_faces_fn, vert_faces_fn, vert_edges_fn)
}

/// Child tags from parent tags (Vtr propagateComponentTags).
fn propagate_tags(p: &Level, c: &mut Level, ci: &ChildIndex) {
    let nv = p.num_vertices;
    // Faces inherit holes
    c.face_holes = match ci.split {
        Split::Quads => {
            let fo = &p.face_offsets;
            let fb = chunk_bounds(p.num_faces());
            let mut holes = zeroed_vec::<bool>(c.num_faces());
            pieces(&mut holes, &fb, |f| fo[f] as usize).into_par_iter().enumerate().for_each(|(k, out)| {
                let o0 = fo[fb[k]] as usize;
                for f in fb[k]..fb[k + 1] {
                    out[fo[f] as usize - o0..fo[f + 1] as usize - o0].fill(p.face_holes[f]);
                }
            });
            holes
        }
        Split::Tris => (0..c.num_faces()).into_par_iter().map(|i| p.face_holes[i / 4]).collect_huge(),
    };
    // Edges: interior to faces are smooth; halves inherit
    let first_half = ci.first_edge_edge as usize;
    c.etags = (0..first_half + 2 * p.num_edges())
        .into_par_iter()
        .map(|i| if i < first_half { ETag::default() } else { p.etags[(i - first_half) / 2] })
        .collect_huge();
    // Vertices: vertex children keep the parent's tags, face children are smooth
    let first_edge_vert = ci.first_edge_vert as usize;
    c.vtags = (0..c.num_vertices)
        .into_par_iter()
        .map(|v| {
            if v < nv {
                p.vtags[v]
            } else if v < first_edge_vert {
                VTag::default()
            } else {
                let t = p.etags[v - first_edge_vert];
                VTag {
                    non_manifold: t.non_manifold,
                    boundary: t.boundary,
                    inf_sharp: false,
                    semi_sharp: false,
                    semi_sharp_edges: t.semi_sharp,
                    rule: if t.semi_sharp || t.inf_sharp { Rule::Crease } else { Rule::Smooth },
                }
            }
        })
        .collect_huge();
}

/// Sharpness decay and rule reclassification (Vtr subdivideSharpnessValues).
fn subdivide_sharpness(p: &Level, c: &mut Level, ci: &ChildIndex, method: CreaseMethod) {
    let nv = p.num_vertices;
    let first_half = ci.first_edge_edge as usize;
    let first_edge_vert = ci.first_edge_vert as usize;
    // Edge halves
    c.edge_sharpness = zeroed_vec(c.etags.len());
    c.edge_sharpness[first_half..]
        .par_chunks_mut(2)
        .zip(c.etags[first_half..].par_chunks_mut(2))
        .enumerate()
        .for_each_init(Vec::<f32>::new, |buf, (e, (sharp, tags))| {
            let ps = p.edge_sharpness[e];
            for j in 0..2 {
                let t = &mut tags[j];
                if t.inf_sharp {
                    sharp[j] = SHARPNESS_INFINITE;
                } else if t.semi_sharp {
                    let s = if method == CreaseMethod::Uniform {
                        crease::decrement_sharpness(ps)
                    } else {
                        let pv = p.edge_verts[e][j] as usize;
                        buf.clear();
                        buf.extend(p.vertex_edges(pv).iter().map(|&x| p.edge_sharpness[x as usize]));
                        crease::subdivide_edge_sharpness_at_vertex(method, ps, buf)
                    };
                    sharp[j] = s;
                    if !crease::is_sharp(s) {
                        t.semi_sharp = false;
                    }
                }
            }
        });
    // Vertex children
    c.vert_sharpness = zeroed_vec(c.num_vertices);
    c.vert_sharpness[..nv].par_iter_mut().zip(c.vtags[..nv].par_iter_mut()).enumerate().for_each(
        |(v, (s, t))| {
            if t.inf_sharp {
                *s = SHARPNESS_INFINITE;
            } else if t.semi_sharp {
                *s = crease::decrement_sharpness(p.vert_sharpness[v]);
                if !crease::is_sharp(*s) {
                    t.semi_sharp = false;
                }
            }
        },
    );
    // Reclassify edge children whose parent edge was semi-sharp
    let etags = &c.etags;
    c.vtags[first_edge_vert..].par_iter_mut().zip(etags[first_half..].par_chunks(2)).for_each(
        |(t, halves)| {
            if !t.semi_sharp_edges {
                return;
            }
            let n = halves[0].semi_sharp as usize + halves[1].semi_sharp as usize;
            t.semi_sharp_edges = n > 0;
            t.rule = crease::vertex_rule(0.0, n);
        },
    );
    // Reclassify vertex children of semi-sharp parents (their edges are the
    // halves at their end of the parent's edges)
    c.vtags[..nv].par_iter_mut().enumerate().for_each(|(v, t)| {
        let pt = p.vtags[v];
        if !pt.semi_sharp && !pt.semi_sharp_edges {
            return;
        }
        let decayed = pt.semi_sharp && !t.semi_sharp;
        if pt.semi_sharp_edges || decayed {
            let (mut inf, mut semi) = (0, 0);
            for (&e, &l) in p.vertex_edges(v).iter().zip(p.vertex_edge_locals(v)) {
                let et = etags[ci.edge_edge(e as usize, l as usize) as usize];
                inf += et.inf_sharp as usize;
                semi += et.semi_sharp as usize;
            }
            t.semi_sharp_edges = semi > 0;
            if !t.semi_sharp && !t.inf_sharp {
                t.rule = crease::vertex_rule(0.0, inf + semi);
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every relation of `l` agrees with face → vertices: each face corner's
    /// edge joins that corner to the next, and the edge → faces, vertex →
    /// faces and vertex → edges lists hold exactly the incidences, with
    /// local indices that point back. Interior vertices of a closed fan list
    /// face i between edges i and i + 1.
    fn check_relations(l: &Level) {
        let mut edge_uses = vec![0usize; l.num_edges()];
        let mut vert_uses = vec![0usize; l.num_vertices];
        for f in 0..l.num_faces() {
            let (fv, fe) = (l.face_vertices(f), l.face_edges(f));
            for j in 0..fv.len() {
                let (a, b) = (fv[j], fv[(j + 1) % fv.len()]);
                let ev = l.edge_verts[fe[j] as usize];
                assert!(ev == [a, b] || ev == [b, a], "face {f} corner {j}: edge {ev:?} is not {a}–{b}");
                edge_uses[fe[j] as usize] += 1;
                vert_uses[fv[j] as usize] += 1;
            }
        }
        for e in 0..l.num_edges() {
            assert_eq!(l.edge_faces(e).len(), edge_uses[e], "edge {e}");
            for (&f, &k) in l.edge_faces(e).iter().zip(l.edge_face_locals(e)) {
                assert_eq!(l.face_edges(f as usize)[k as usize], e as u32, "edge {e} face {f}");
            }
        }
        for v in 0..l.num_vertices {
            let (vf, ve) = (l.vertex_faces(v), l.vertex_edges(v));
            assert_eq!(vf.len(), vert_uses[v], "vertex {v}");
            for (&f, &k) in vf.iter().zip(l.vertex_face_locals(v)) {
                assert_eq!(l.face_vertices(f as usize)[k as usize], v as u32, "vertex {v} face {f}");
            }
            for (&e, &k) in ve.iter().zip(l.vertex_edge_locals(v)) {
                assert_eq!(l.edge_verts[e as usize][k as usize], v as u32, "vertex {v} edge {e}");
            }
            if ve.len() == vf.len() && !l.vtags[v].non_manifold {
                for i in 0..vf.len() {
                    let fe = l.face_edges(vf[i] as usize);
                    assert!(
                        fe.contains(&ve[i]) && fe.contains(&ve[(i + 1) % ve.len()]),
                        "vertex {v} fan {i}"
                    );
                }
            }
        }
        let edges: usize = (0..l.num_vertices).map(|v| l.vertex_edges(v).len()).sum();
        assert_eq!(edges, 2 * l.num_edges());
    }

    /// An n×n grid of quads on a torus (closed, so every vertex has a full
    /// fan), with every seventh quad split into two triangles when `mixed`.
    fn torus_grid(n: u32, mixed: bool) -> Level {
        let at = |i: u32, j: u32| (i % n) * n + j % n;
        let (mut offsets, mut verts) = (vec![0u32], Vec::new());
        for i in 0..n {
            for j in 0..n {
                let q = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
                if mixed && (i * n + j).is_multiple_of(7) {
                    verts.extend([q[0], q[1], q[2], q[0], q[2], q[3]]);
                    offsets.extend([verts.len() as u32 - 3, verts.len() as u32]);
                } else {
                    verts.extend(q);
                    offsets.push(verts.len() as u32);
                }
            }
        }
        let mut l = Level::from_faces((n * n) as usize, &offsets, &verts);
        l.apply_tags(false, false);
        l
    }

    /// The tables are written per task over chunks of `CHUNK` parent items;
    /// the goldens' cages fit in one chunk, so this checks the offsets where
    /// chunks meet, on parents of 2–4 chunks of faces, edges and vertices.
    #[test]
    fn refinement_across_many_chunks_keeps_every_relation_consistent() {
        let n = 140; // 19,600 vertices, 39,200 edges
        assert!(n * n > CHUNK as u32);
        let quads = torus_grid(n, true);
        check_relations(&quads);
        check_relations(&refine_level(&quads, Split::Quads, CreaseMethod::Uniform));
        let tris = {
            let q = torus_grid(n, false);
            let mut verts = Vec::new();
            for f in 0..q.num_faces() {
                let v = q.face_vertices(f);
                verts.extend([v[0], v[1], v[2], v[0], v[2], v[3]]);
            }
            let offsets: Vec<u32> = (0..=verts.len() as u32 / 3).map(|i| 3 * i).collect();
            let mut l = Level::from_faces(q.num_vertices, &offsets, &verts);
            l.apply_tags(false, false);
            l
        };
        assert!(tris.num_faces() > 2 * CHUNK);
        check_relations(&refine_level(&tris, Split::Tris, CreaseMethod::Uniform));
    }
}
