//! World-frame cores: every body's core vertices and face planes posed once per step.
//!
//! The narrow phase of a pair then works on world coordinates directly: no quaternion to
//! matrix conversion, no per-pair transform of the vertices, and the data of neighbouring
//! bodies lie next to each other in memory (bodies are stored in chunks of
//! [`POSED_CHUNK`] consecutive bodies, each chunk in flat arrays), so a step touches each
//! body's posed core once per pair instead of re-deriving it. Side planes of faces and the
//! into-face vectors of edges are not stored: they are rebuilt on the fly from the posed
//! vertices and normals in the few places that need them (closest points outside a face,
//! edge-pair cone tests).
//!
//! **Invariant:** the posed data of a body is a pure function of its shape and pose, so
//! posing chunks in parallel gives results independent of the thread count.

use glam::{DMat3, DVec3};

use crate::narrow::Pose;
use crate::shape::{Closest, ConvexShape, Feature};

/// Relative margin (to the range) by which a point must lie inside the Voronoi region of
/// its cached closest feature for [`PosedCore::closest_cached`] to take it without a
/// search: far above the round-off of the region tests (about 1e-16 of the coordinates),
/// so whenever it decides, the search would have picked the same feature.
pub const REGION_MARGIN: f64 = 1e-9;

/// Least distance along a cached edge from its ends, relative to the distance of the
/// point, for [`PosedCore::closest_cached`] to take the edge: the end vertex is then
/// farther by (10⁻⁶)² = 10⁻¹² relative in the squared distance, a thousand times the
/// round-off of the search's comparison.
const EDGE_END_MARGIN: f64 = 1e-6;

/// The closest point q of an edge or vertex to p at squared distance d2, when in range.
#[inline(always)]
fn point_closest(p: DVec3, q: DVec3, d2: f64, range: f64, feature: Feature) -> Option<Closest> {
    let d = d2.sqrt();
    if d >= range || d <= 0.0 {
        return None;
    }
    Some(Closest {
        distance: d,
        point: q,
        normal: (p - q) / d,
        feature,
    })
}

/// Bodies per chunk of [`PosedCores`] (the unit of parallel posing).
pub const POSED_CHUNK: usize = 256;

/// One side of a face polygon: the face across it, the edge it lies on, and the cosine
/// between the two faces' normals (rotation invariant).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SideTopology {
    /// The cosine between this face's normal and the normal of the face across the side.
    pub cos: f64,
    /// The face across the side.
    pub across: u16,
    /// The edge the side lies on.
    pub edge: u16,
}

/// One edge: end vertices, adjacent faces, and whether face 0 runs along it from `v[1]`
/// to `v[0]` (the sign of the into-face vectors rebuilt from the normals).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeTopology {
    /// End vertices (as in [`crate::Edge::v`]).
    pub v: [u16; 2],
    /// Adjacent faces (as in [`crate::Edge::faces`]).
    pub faces: [u16; 2],
    /// Whether face 0 runs along the edge from v[1] to v[0].
    pub flip: bool,
    /// 1 / length of the edge (rotation invariant).
    pub inv_len: f64,
    /// The cosine between the normals of the two adjacent faces (rotation invariant).
    pub cos: f64,
}

/// One body's posed core (world frame) with the topology the narrow phase needs, in
/// compact arrays next to each other in memory; borrowed from [`PosedCores`] or a
/// [`PosedBuffer`].
#[derive(Clone, Copy, Debug)]
pub struct PosedCore<'a> {
    /// Core vertices (world), in the shape's vertex order.
    pub vertices: &'a [DVec3],
    /// Outward unit face normals (world), in the shape's face order.
    pub normals: &'a [DVec3],
    /// Face plane offsets (world): `normal · x = offset` on the face plane.
    pub offsets: &'a [f64],
    /// Per face: first side and number of sides.
    pub faces: &'a [[u16; 2]],
    /// Sides of all faces, face by face (aligned with [`ConvexShape::sides`]).
    pub sides: &'a [SideTopology],
    /// Edges (aligned with [`ConvexShape::edges`]).
    pub edges: &'a [EdgeTopology],
}

/// The compact topology of one shape: appended to the three lists.
fn topology(
    shape: &ConvexShape,
    faces: &mut Vec<[u16; 2]>,
    sides: &mut Vec<SideTopology>,
    edges: &mut Vec<EdgeTopology>,
) {
    let v = shape.vertices();
    let fs = shape.faces();
    faces.extend(
        fs.iter()
            .map(|f| [f.first_side as u16, f.side_count as u16]),
    );
    for (f, face) in fs.iter().enumerate() {
        for k in face.first_side..face.first_side + face.side_count {
            let edge = shape.face_edges()[k as usize];
            let e = &shape.edges()[edge as usize];
            let g = if e.faces[0] as usize == f {
                e.faces[1]
            } else {
                e.faces[0]
            };
            sides.push(SideTopology {
                cos: face.normal.dot(fs[g as usize].normal),
                across: g as u16,
                edge: edge as u16,
            });
        }
    }
    edges.extend(shape.edges().iter().map(|e| {
        let d = v[e.v[1] as usize] - v[e.v[0] as usize];
        EdgeTopology {
            v: [e.v[0] as u16, e.v[1] as u16],
            faces: [e.faces[0] as u16, e.faces[1] as u16],
            flip: fs[e.faces[0] as usize].normal.cross(d).dot(e.into_face[0]) < 0.0,
            inv_len: 1.0 / d.length(),
            cos: fs[e.faces[0] as usize]
                .normal
                .dot(fs[e.faces[1] as usize].normal),
        }
    }));
}

/// Posed cores of consecutive bodies `first..first + len` in flat arrays.
#[derive(Clone, Debug, Default)]
pub struct PosedChunk {
    first: usize,
    shape_of: Vec<u32>,
    /// Per body: start of its vertices, faces, sides, edges (one more entry at the end).
    starts: Vec<[u32; 4]>,
    vertices: Vec<DVec3>,
    normals: Vec<DVec3>,
    offsets: Vec<f64>,
    faces: Vec<[u16; 2]>,
    sides: Vec<SideTopology>,
    edges: Vec<EdgeTopology>,
}

#[inline]
fn pose_into(
    shape: &ConvexShape,
    rot: &DMat3,
    x: DVec3,
    vertices: &mut [DVec3],
    normals: &mut [DVec3],
    offsets: &mut [f64],
) {
    for (o, v) in vertices.iter_mut().zip(shape.vertices()) {
        *o = *rot * *v + x;
    }
    for ((n, d), f) in normals
        .iter_mut()
        .zip(offsets.iter_mut())
        .zip(shape.faces())
    {
        *n = *rot * f.normal;
        *d = f.offset + n.dot(x);
    }
}

impl PosedChunk {
    /// The layout of bodies `first..first + ids.len()` whose cores are `shapes[ids[k]]`
    /// (not yet posed).
    fn new(first: usize, ids: &[u32], shapes: &[ConvexShape]) -> Self {
        let mut ch = PosedChunk {
            first,
            shape_of: ids.to_vec(),
            starts: vec![[0; 4]],
            ..Default::default()
        };
        for &s in ids {
            let shape = &shapes[s as usize];
            topology(shape, &mut ch.faces, &mut ch.sides, &mut ch.edges);
            let nv = ch.starts.last().map_or(0, |s| s[0]) + shape.vertices().len() as u32;
            ch.starts.push([
                nv,
                ch.faces.len() as u32,
                ch.sides.len() as u32,
                ch.edges.len() as u32,
            ]);
        }
        let (nv, nf) = (ch.starts.last().map_or(0, |s| s[0]), ch.faces.len());
        ch.vertices = vec![DVec3::ZERO; nv as usize];
        ch.normals = vec![DVec3::ZERO; nf];
        ch.offsets = vec![0.0; nf];
        ch
    }

    /// Poses the chunk's bodies from the world's pose arrays (indexed by body).
    pub fn pose(&mut self, shapes: &[ConvexShape], positions: &[DVec3], rotations: &[glam::DQuat]) {
        for (k, &s) in self.shape_of.iter().enumerate() {
            let i = self.first + k;
            let rot = DMat3::from_quat(rotations[i]);
            let ([v0, f0, ..], [v1, f1, ..]) = (self.starts[k], self.starts[k + 1]);
            let (v0, v1, f0, f1) = (v0 as usize, v1 as usize, f0 as usize, f1 as usize);
            pose_into(
                &shapes[s as usize],
                &rot,
                positions[i],
                &mut self.vertices[v0..v1],
                &mut self.normals[f0..f1],
                &mut self.offsets[f0..f1],
            );
        }
    }

    #[inline]
    fn core(&self, k: usize) -> PosedCore<'_> {
        let ([v0, f0, s0, e0], [v1, f1, s1, e1]) = (self.starts[k], self.starts[k + 1]);
        let r = |a: u32, b: u32| a as usize..b as usize;
        PosedCore {
            vertices: &self.vertices[r(v0, v1)],
            normals: &self.normals[r(f0, f1)],
            offsets: &self.offsets[r(f0, f1)],
            faces: &self.faces[r(f0, f1)],
            sides: &self.sides[r(s0, s1)],
            edges: &self.edges[r(e0, e1)],
        }
    }
}

/// The posed cores of all bodies of a world, refreshed each step by posing its chunks
/// (in parallel, by the caller).
#[derive(Clone, Debug, Default)]
pub struct PosedCores {
    chunks: Vec<PosedChunk>,
    shape_of: Vec<u32>,
}

impl PosedCores {
    /// Lays out the arrays for bodies whose cores are `shapes[shape_of[i]]` (call when
    /// bodies are added or shapes change; the poses are then stale until each chunk is
    /// posed).
    pub fn layout(&mut self, shapes: &[ConvexShape], shape_of: &[u32]) {
        self.shape_of = shape_of.to_vec();
        self.chunks = shape_of
            .chunks(POSED_CHUNK)
            .enumerate()
            .map(|(c, ids)| PosedChunk::new(c * POSED_CHUNK, ids, shapes))
            .collect();
    }

    /// Whether the layout matches these bodies' shape ids.
    pub fn matches(&self, shape_of: &[u32]) -> bool {
        self.shape_of == shape_of
    }

    /// The chunks, to pose (in parallel) with [`PosedChunk::pose`].
    pub fn chunks_mut(&mut self) -> &mut [PosedChunk] {
        &mut self.chunks
    }

    /// Number of bodies laid out.
    pub fn len(&self) -> usize {
        self.shape_of.len()
    }

    /// Whether no body is laid out.
    pub fn is_empty(&self) -> bool {
        self.shape_of.is_empty()
    }

    /// The posed core of body `i`.
    ///
    /// # Panics
    /// If `i` is not a laid-out body.
    #[inline]
    pub fn core(&self, i: usize) -> PosedCore<'_> {
        self.chunks[i / POSED_CHUNK].core(i % POSED_CHUNK)
    }
}

/// A single body's posed core (for one-off queries and tests): a one-body
/// [`PosedChunk`], laid out again at each call.
#[derive(Clone, Debug, Default)]
pub struct PosedBuffer {
    chunk: PosedChunk,
}

impl PosedBuffer {
    /// Poses `shape` at `pose` into the buffer and returns the view.
    pub fn pose(&mut self, shape: &ConvexShape, pose: &Pose) -> PosedCore<'_> {
        let shapes = std::slice::from_ref(shape);
        self.chunk = PosedChunk::new(0, &[0], shapes);
        self.chunk.pose(
            shapes,
            std::slice::from_ref(&pose.position),
            std::slice::from_ref(&pose.rotation),
        );
        self.chunk.core(0)
    }
}

impl<'a> PosedCore<'a> {
    /// The core with every slice cut to the lengths of a tetrahedron (4 vertices, 4
    /// triangular faces, 6 edges), or `None` if it is not one: the narrow phase's
    /// unrolled path.
    #[inline(always)]
    pub fn as_tetrahedron(&self) -> Option<PosedCore<'a>> {
        if self.vertices.len() == 4
            && self.normals.len() == 4
            && self.offsets.len() == 4
            && self.faces.len() == 4
            && self.sides.len() == 12
            && self.edges.len() == 6
        {
            Some(PosedCore {
                vertices: &self.vertices[..4],
                normals: &self.normals[..4],
                offsets: &self.offsets[..4],
                faces: &self.faces[..4],
                sides: &self.sides[..12],
                edges: &self.edges[..6],
            })
        } else {
            None
        }
    }

    /// Signed distances of every point to every face plane, point-major, into `out`.
    #[inline(always)]
    pub fn plane_distances(&self, points: &[DVec3], out: &mut Vec<f64>) {
        let nf = self.normals.len();
        crate::narrow::set_len(out, points.len() * nf, 0.0);
        if nf == 0 {
            return;
        }
        for (row, p) in out.chunks_exact_mut(nf).zip(points) {
            for ((o, n), d) in row.iter_mut().zip(self.normals).zip(self.offsets) {
                *o = n.dot(*p) - d;
            }
        }
    }

    /// The unit into-face vectors of edge `e` (world): in each adjacent face's plane,
    /// perpendicular to the edge, pointing into the face.
    #[inline]
    pub fn into_face(&self, e: usize) -> [DVec3; 2] {
        let edge = &self.edges[e];
        let d = self.vertices[edge.v[1] as usize] - self.vertices[edge.v[0] as usize];
        let s = if edge.flip {
            -edge.inv_len
        } else {
            edge.inv_len
        };
        [
            self.normals[edge.faces[0] as usize].cross(d) * s,
            d.cross(self.normals[edge.faces[1] as usize]) * s,
        ]
    }

    /// Closest point of the posed core to `p` (world), given the signed distances `plane[f]`
    /// of `p` to every face plane; `None` when the distance is at least `range`. The same
    /// search as [`ConvexShape::closest_point`], in world coordinates, with the
    /// face-interior test done on the plane distances alone: the projection of p onto
    /// face f is inside f iff it lies below the plane of each face across a side of f.
    #[inline(always)]
    pub fn closest_with_planes(&self, p: DVec3, plane: &[f64], range: f64) -> Option<Closest> {
        self.closest_feature_with_planes(p, plane, range).0
    }

    /// [`PosedCore::closest_with_planes`] with the feature whose Voronoi region holds p
    /// outside the core, also when it is out of range (`None` when p is inside the core,
    /// beyond the range of a face plane, or the search found nothing): what
    /// [`PosedCore::closest_cached`] takes next step.
    #[inline(always)]
    pub fn closest_feature_with_planes(
        &self,
        p: DVec3,
        plane: &[f64],
        range: f64,
    ) -> (Option<Closest>, Option<Feature>) {
        let (mut best_f, mut best_s) = (0usize, f64::NEG_INFINITY);
        for (f, &s) in plane.iter().enumerate() {
            if s > best_s {
                best_s = s;
                best_f = f;
            }
        }
        if best_s >= range {
            return (None, None);
        }
        if best_s <= 0.0 {
            let n = self.normals[best_f];
            let inside = Closest {
                distance: best_s,
                point: p - n * best_s,
                normal: n,
                feature: Feature::Face(best_f as u32),
            };
            return (Some(inside), None);
        }
        let sides_of = |f: usize| {
            let [first, count] = self.faces[f];
            &self.sides[first as usize..(first + count) as usize]
        };
        for (f, &s) in plane.iter().enumerate() {
            if s <= 0.0 || s >= range {
                continue;
            }
            // The projection q = p − s n_f lies inside face f iff it is below the plane
            // of every face g across a side of f: s_g − s (n_f · n_g) <= 0.
            if sides_of(f)
                .iter()
                .all(|side| plane[side.across as usize] - s * side.cos <= 0.0)
            {
                let feature = Feature::Face(f as u32);
                return (Some(self.face_closest(p, f, s)), Some(feature));
            }
        }
        let mut best: Option<(f64, DVec3, Feature)> = None;
        for (f, &s) in plane.iter().enumerate() {
            if s <= 0.0 {
                continue;
            }
            for side in sides_of(f) {
                // An edge between two faces in front of p is visited from the first.
                let g = side.across as usize;
                if g < f && plane[g] > 0.0 {
                    continue;
                }
                let e = side.edge;
                let edge = self.edges[e as usize];
                let a = self.vertices[edge.v[0] as usize];
                let b = self.vertices[edge.v[1] as usize];
                // Closest point of the segment (the edge's stored 1/length: no division).
                let ab = b - a;
                let t = ((p - a).dot(ab) * edge.inv_len * edge.inv_len).clamp(0.0, 1.0);
                // A vertex is taken as it is (the cache's evaluation must agree).
                let q = if t >= 1.0 { b } else { a + ab * t };
                let d2 = (p - q).length_squared();
                if best.is_none_or(|(bd, _, _)| d2 < bd) {
                    let feature = if t <= 0.0 {
                        Feature::Vertex(edge.v[0] as u32)
                    } else if t >= 1.0 {
                        Feature::Vertex(edge.v[1] as u32)
                    } else {
                        Feature::Edge(e as u32)
                    };
                    best = Some((d2, q, feature));
                }
            }
        }
        let Some((d2, q, feature)) = best else {
            return (None, None);
        };
        (point_closest(p, q, d2, range, feature), Some(feature))
    }

    #[inline(always)]
    fn face_closest(&self, p: DVec3, f: usize, s: f64) -> Closest {
        let n = self.normals[f];
        Closest {
            distance: s,
            point: p - n * s,
            normal: n,
            feature: Feature::Face(f as u32),
        }
    }

    /// The closest point of `p` when `feature` (last step's, from
    /// [`PosedCore::closest_feature_with_planes`]) still owns p's Voronoi region by a
    /// margin of [`REGION_MARGIN`] × range: exactly what the search would return then
    /// (the same arithmetic on the same feature), found by testing one region instead of
    /// searching. `None` when the region test fails and the caller must search.
    #[inline(always)]
    pub fn closest_cached(
        &self,
        p: DVec3,
        plane: &[f64],
        range: f64,
        feature: Feature,
    ) -> Option<Option<Closest>> {
        let m = REGION_MARGIN * range;
        match feature {
            Feature::Face(f) => {
                let f = f as usize;
                let s = *plane.get(f)?;
                let [first, count] = *self.faces.get(f)?;
                let sides = self.sides.get(first as usize..(first + count) as usize)?;
                // Strictly outside f, every projection test passed with room to spare,
                // and no face plane beyond range (the caller skips those points).
                let inside = s > m
                    && s < range
                    && sides
                        .iter()
                        .all(|side| plane[side.across as usize] - s * side.cos <= -m);
                inside.then(|| Some(self.face_closest(p, f, s)))
            }
            Feature::Edge(e) => {
                let edge = self.edges.get(e as usize)?;
                let (s0, s1) = (plane[edge.faces[0] as usize], plane[edge.faces[1] as usize]);
                let a = self.vertices[edge.v[0] as usize];
                let ab = self.vertices[edge.v[1] as usize] - a;
                let t = (p - a).dot(ab) * edge.inv_len * edge.inv_len;
                // p − q inside the cone of the two face normals (α n_0 + β n_1 with
                // α (1 − c²) = s_0 − c s_1, β likewise), with room.
                if !(s0 - edge.cos * s1 >= m && s1 - edge.cos * s0 >= m) {
                    return None;
                }
                let q = a + ab * t.clamp(0.0, 1.0);
                let d2 = (p - q).length_squared();
                // Interior of the edge, and far enough from its ends that an end is farther
                // by much more than round-off: near an end the squared distances to the edge
                // and to the end vertex differ only by (t L)², second order.
                let l2 = d2 * EDGE_END_MARGIN * EDGE_END_MARGIN * edge.inv_len * edge.inv_len;
                let room = t.min(1.0 - t);
                let inside = room >= REGION_MARGIN && room * room >= l2;
                inside.then(|| point_closest(p, q, d2, range, Feature::Edge(e)))
            }
            Feature::Vertex(v) => {
                let q = *self.vertices.get(v as usize)?;
                let dp = p - q;
                // Inside the vertex's normal cone: p − v makes an obtuse angle, with room,
                // with every edge leaving v.
                let inside = self.edges.iter().all(|edge| {
                    let w = if edge.v[0] as u32 == v {
                        edge.v[1]
                    } else if edge.v[1] as u32 == v {
                        edge.v[0]
                    } else {
                        return true;
                    };
                    dp.dot(self.vertices[w as usize] - q) * edge.inv_len <= -m
                });
                inside.then(|| point_closest(p, q, dp.length_squared(), range, feature))
            }
        }
    }
}
