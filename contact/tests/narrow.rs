//! Narrow-phase checks: closest distances against parry3d's GJK, contact counts of
//! canonical configurations, wall contacts.

use glam::{DQuat, DVec3};
use krossa_contact::{
    ConvexShape, FeatureContact, KIND_EDGE_EDGE, NO_WITNESS, NarrowScratch, PairCache, Pose,
    PosedBuffer, PosedWall, WallMesh, WallScratch, body_contacts, core_distance, posed_contacts,
    posed_contacts_cached, wall_contacts,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_unit(rng: &mut ChaCha8Rng) -> DVec3 {
    loop {
        let v = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let l = v.length();
        if l > 0.1 && l <= 1.0 {
            return v / l;
        }
    }
}

fn random_rotation(rng: &mut ChaCha8Rng) -> DQuat {
    DQuat::from_axis_angle(
        random_unit(rng),
        rng.random_range(0.0..std::f64::consts::TAU),
    )
}

/// A random core: a tetrahedron, a box, or the hull of 14 points (parry's hull).
fn random_shape(rng: &mut ChaCha8Rng) -> Option<(ConvexShape, Vec<DVec3>)> {
    match rng.random_range(0..3) {
        0 => {
            let v: [DVec3; 4] =
                std::array::from_fn(|_| random_unit(rng) * rng.random_range(0.3..1.0));
            let c = v.iter().copied().sum::<DVec3>() / 4.0;
            let v = v.map(|p| p - c);
            let vol = (v[1] - v[0]).cross(v[2] - v[0]).dot(v[3] - v[0]).abs() / 6.0;
            if vol < 0.01 {
                return None;
            }
            Some((ConvexShape::tetrahedron(v).ok()?, v.to_vec()))
        }
        1 => {
            let h = DVec3::new(
                rng.random_range(0.1..1.0),
                rng.random_range(0.1..1.0),
                rng.random_range(0.1..1.0),
            );
            let v: Vec<DVec3> = (0..8)
                .map(|i| {
                    DVec3::new(
                        if i & 1 == 0 { -h.x } else { h.x },
                        if i & 2 == 0 { -h.y } else { h.y },
                        if i & 4 == 0 { -h.z } else { h.z },
                    )
                })
                .collect();
            let faces = vec![
                vec![0, 2, 3, 1],
                vec![4, 5, 7, 6],
                vec![0, 1, 5, 4],
                vec![2, 6, 7, 3],
                vec![0, 4, 6, 2],
                vec![1, 3, 7, 5],
            ];
            Some((ConvexShape::new(v.clone(), &faces).ok()?, v))
        }
        _ => {
            let pts: Vec<glam::Vec3> = (0..14)
                .map(|_| {
                    let p = random_unit(rng) * rng.random_range(0.5..1.0);
                    glam::Vec3::new(p.x as f32, p.y as f32, p.z as f32)
                })
                .collect();
            let (hv, ht) = parry3d::transformation::convex_hull(&pts);
            let v: Vec<DVec3> = hv
                .iter()
                .map(|p| DVec3::new(p.x as f64, p.y as f64, p.z as f64))
                .collect();
            let faces: Vec<Vec<usize>> = ht
                .iter()
                .map(|t| t.iter().map(|&i| i as usize).collect())
                .collect();
            Some((ConvexShape::new(v.clone(), &faces).ok()?, v))
        }
    }
}

fn parry_pose(p: &Pose) -> parry3d::math::Pose {
    let t = glam::Vec3::new(
        p.position.x as f32,
        p.position.y as f32,
        p.position.z as f32,
    );
    let q = p.rotation;
    let r = glam::Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize();
    parry3d::math::Pose::from_parts(t, r)
}

fn parry_shape(v: &[DVec3]) -> parry3d::shape::ConvexPolyhedron {
    let pts: Vec<glam::Vec3> = v
        .iter()
        .map(|p| glam::Vec3::new(p.x as f32, p.y as f32, p.z as f32))
        .collect();
    parry3d::shape::ConvexPolyhedron::from_convex_hull(&pts).expect("hull of a valid shape")
}

/// 10⁴ random pairs (tetrahedra, boxes, 14-point hulls; sizes ~1 m, gaps up to ~2 m): the
/// smallest core distance among the narrow phase's contacts (range 2 m), and the
/// brute-force core distance, agree with parry3d's GJK: never above it by more than
/// 1e-5 m (f32 rounding of parry's inputs, ~1e-7 relative), and below it by at most
/// 1e-5 m + 1e-3 d. The asymmetry is parry's: its f32 GJK stops early and overestimates
/// (seen up to 7e-4 d on ~0.1% of pairs), while every distance we report is attained by
/// two actual core points, so it can only be larger than the truth, never smaller.
#[test]
fn closest_distance_matches_parry_gjk() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut scratch = NarrowScratch::default();
    let mut contacts: Vec<FeatureContact> = Vec::new();
    let (mut checked, mut worst) = (0usize, 0.0f64);
    while checked < 10_000 {
        let Some((sa, va)) = random_shape(&mut rng) else {
            continue;
        };
        let Some((sb, vb)) = random_shape(&mut rng) else {
            continue;
        };
        let pa = Pose {
            position: DVec3::ZERO,
            rotation: random_rotation(&mut rng),
        };
        let dir = random_unit(&mut rng);
        let pb = Pose {
            position: dir * rng.random_range(0.3..2.5),
            rotation: random_rotation(&mut rng),
        };
        let (ka, kb) = (parry_shape(&va), parry_shape(&vb));
        let reference = parry3d::query::distance(&parry_pose(&pa), &ka, &parry_pose(&pb), &kb)
            .expect("convex-convex distance is supported")
            .distance as f64;
        if reference < 1e-3 {
            continue; // overlapping cores: not a distance query
        }
        let r = 1.0;
        contacts.clear();
        body_contacts(&sa, &pa, r, &sb, &pb, r, &mut scratch, &mut contacts);
        let tol_above = 1e-5;
        let tol_below = 1e-5 + 1e-3 * reference;
        let agrees = |d: f64| d - reference < tol_above && reference - d < tol_below;
        let brute = core_distance(&sa, &pa, &sb, &pb);
        assert!(agrees(brute), "brute {brute} vs parry {reference}");
        if reference < 2.0 - 1e-3 {
            let nearest = contacts
                .iter()
                .map(|c| c.core_distance)
                .fold(f64::INFINITY, f64::min);
            assert!(
                agrees(nearest),
                "narrow phase {nearest} vs parry {reference} ({} contacts)",
                contacts.len()
            );
            // The narrow phase finds exactly the brute-force minimum.
            assert!((nearest - brute).abs() < 1e-12, "{nearest} vs {brute}");
            worst = worst.max(nearest - reference);
            // Every contact's overlap matches its distance, normals are unit.
            for c in &contacts {
                assert!((c.overlap - (2.0 - c.core_distance)).abs() < 1e-12);
                assert!((c.normal.length() - 1.0).abs() < 1e-12);
            }
        }
        checked += 1;
    }
    assert!(worst < 1e-5, "worst excess over parry {worst}");
}

fn regular_tet(edge: f64) -> [DVec3; 4] {
    // Vertices of a regular tetrahedron centred at the origin, one face down (z = -h/4).
    let r = edge / 3f64.sqrt();
    let h = edge * (2.0f64 / 3.0).sqrt();
    let base = |k: f64| {
        let a = k * std::f64::consts::TAU / 3.0;
        DVec3::new(r * a.cos(), r * a.sin(), -h / 4.0)
    };
    [
        base(0.0),
        base(1.0),
        base(2.0),
        DVec3::new(0.0, 0.0, 0.75 * h),
    ]
}

/// Two regular tetrahedra face to face, the upper one turned 60° (a star of David seen
/// from above): the six crossing edge pairs are contacts, all at the face gap, and no
/// vertex is in range.
#[test]
fn face_to_face_tetrahedra_give_six_edge_contacts() {
    let tet = ConvexShape::tetrahedron(regular_tet(0.02)).unwrap();
    let h = 0.02 * (2.0f64 / 3.0).sqrt();
    let r = 5e-4;
    let gap = 8e-4;
    let flip = DQuat::from_rotation_x(std::f64::consts::PI);
    let a = Pose {
        position: DVec3::ZERO,
        rotation: flip * DQuat::from_rotation_z(std::f64::consts::FRAC_PI_3),
    };
    // a's face is now up at z = h/4; b's face down at z = h/4 + gap.
    let b = Pose {
        position: DVec3::new(0.0, 0.0, h / 2.0 + gap),
        rotation: DQuat::IDENTITY,
    };
    let mut out = Vec::new();
    body_contacts(
        &tet,
        &a,
        r,
        &tet,
        &b,
        r,
        &mut NarrowScratch::default(),
        &mut out,
    );
    assert_eq!(out.len(), 6, "{out:?}");
    for c in &out {
        assert_eq!(c.key >> 62, KIND_EDGE_EDGE);
        assert!((c.core_distance - gap).abs() < 1e-12);
        assert!((c.normal - DVec3::Z).length() < 1e-9);
        assert!((c.r_star - r / 2.0).abs() < 1e-15);
    }
}

/// A small tetrahedron resting face down on a larger one's face: three vertex-face
/// contacts (R* = r), normals along the face normal.
#[test]
fn small_face_on_large_face_gives_three_vertex_contacts() {
    let big = ConvexShape::tetrahedron(regular_tet(0.05)).unwrap();
    let small = ConvexShape::tetrahedron(regular_tet(0.01)).unwrap();
    let hb = 0.05 * (2.0f64 / 3.0).sqrt();
    let hs = 0.01 * (2.0f64 / 3.0).sqrt();
    let r = 5e-4;
    let gap = 6e-4;
    let flip = DQuat::from_rotation_x(std::f64::consts::PI);
    let a = Pose {
        position: DVec3::ZERO,
        rotation: flip,
    };
    let b = Pose {
        position: DVec3::new(0.0, 0.0, hb / 4.0 + hs / 4.0 + gap),
        rotation: DQuat::IDENTITY,
    };
    let mut out = Vec::new();
    body_contacts(
        &big,
        &a,
        r,
        &small,
        &b,
        r,
        &mut NarrowScratch::default(),
        &mut out,
    );
    assert_eq!(out.len(), 3, "{out:?}");
    for c in &out {
        assert!((c.core_distance - gap).abs() < 1e-12);
        assert!((c.normal - DVec3::Z).length() < 1e-9);
        assert!((c.r_star - r).abs() < 1e-15);
        // Contact point halfway between the dilated surfaces.
        let mid = hb / 4.0 + gap / 2.0;
        assert!((c.point.z - mid).abs() < 1e-12);
    }
}

/// Coplanar triangles of a box are merged: 6 faces, 12 edges, 8 vertices.
#[test]
fn coplanar_triangles_merge() {
    let v: Vec<DVec3> = (0..8)
        .map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let tris: Vec<Vec<usize>> = quads
        .iter()
        .flat_map(|q| [vec![q[0], q[1], q[2]], vec![q[0], q[2], q[3]]])
        .collect();
    let s = ConvexShape::new(v, &tris).unwrap();
    assert_eq!(s.faces().len(), 6);
    assert_eq!(s.edges().len(), 12);
    for f in 0..6 {
        assert_eq!(s.face_vertices(f).len(), 4);
    }
}

/// Bad shapes are errors, not panics.
#[test]
fn invalid_shapes_are_rejected() {
    let flat = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)];
    assert!(ConvexShape::tetrahedron(flat).is_err());
    let v = regular_tet(1.0).to_vec();
    assert!(ConvexShape::new(v.clone(), &[vec![0, 1, 2], vec![0, 1, 3], vec![0, 2, 3]]).is_err());
    assert!(
        ConvexShape::new(
            v,
            &[vec![0, 1, 2], vec![0, 1, 3], vec![0, 2, 3], vec![1, 2, 9]]
        )
        .is_err()
    );
}

fn square_floor(half: f64) -> WallMesh {
    let v = vec![
        DVec3::new(-half, -half, 0.0),
        DVec3::new(half, -half, 0.0),
        DVec3::new(half, half, 0.0),
        DVec3::new(-half, half, 0.0),
    ];
    WallMesh::new(v, vec![[0, 1, 2], [0, 2, 3]]).unwrap()
}

/// A tetrahedron standing face down on a floor made of two triangles, one of its base
/// vertices right above the shared diagonal: exactly three contacts (one per base vertex,
/// none doubled by the diagonal), each at the gap.
#[test]
fn wall_contacts_do_not_double_count_shared_edges() {
    let floor = square_floor(1.0);
    let mut posed = PosedWall::default();
    floor.pose_into(DQuat::IDENTITY, DVec3::ZERO, &mut posed);
    // The diagonal is flat: not a feature edge; the corners are boundary vertices.
    assert!(floor.edges().iter().filter(|e| e.feature).count() == 4);
    let tet = ConvexShape::tetrahedron(regular_tet(0.02)).unwrap();
    let h = 0.02 * (2.0f64 / 3.0).sqrt();
    let r = 5e-4;
    let gap = 3e-4;
    // Rotate about z so that vertex 0 lies on the line x = y (the diagonal 0-2).
    let rot = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_4);
    let pose = Pose {
        position: DVec3::new(0.0, 0.0, h / 4.0 + gap),
        rotation: rot,
    };
    let mut out = Vec::new();
    wall_contacts(
        &PosedBuffer::default().pose(&tet, &pose),
        r,
        &floor,
        &posed,
        0.0,
        &[0, 1],
        &mut WallScratch::default(),
        &mut out,
    );
    assert_eq!(out.len(), 3, "{out:?}");
    for c in &out {
        assert!((c.contact.core_distance - gap).abs() < 1e-12);
        assert!((c.contact.normal + DVec3::Z).length() < 1e-12);
    }
}

/// The pair cache never changes a result: over 300 random trajectories of two random cores
/// (the last 100 two tetrahedra) drifting and tumbling through each other (approach,
/// contact, separation; 400 steps each), `posed_contacts_cached` with its cache carried
/// from step to step returns exactly (bit for bit) the contacts of `posed_contacts`; and
/// the cache does work: a witness is in use on a good share of the non-touching steps,
/// and the cached closest features decide most vertex queries of touching tetrahedra.
#[test]
fn pair_cache_never_changes_a_contact() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut buf_a, mut buf_b) = (PosedBuffer::default(), PosedBuffer::default());
    let (mut s1, mut s2) = (NarrowScratch::default(), NarrowScratch::default());
    let (mut plain, mut witnessed) = (Vec::new(), Vec::new());
    let (mut empty_steps, mut witnessed_steps, mut contact_steps) = (0usize, 0usize, 0usize);
    let mut trajectories = 0;
    let mut tet_contact_steps = 0usize;
    while trajectories < 300 {
        let (Some((sa, _)), Some((sb, _))) = (random_shape(&mut rng), random_shape(&mut rng))
        else {
            continue;
        };
        let tets = sa.vertices().len() == 4 && sb.vertices().len() == 4;
        if trajectories >= 200 && !tets {
            continue;
        }
        trajectories += 1;
        let r = rng.random_range(0.01..0.1);
        let start = random_unit(&mut rng) * 2.5;
        let velocity = -start / 200.0 + random_unit(&mut rng) * 0.002;
        let (axis_a, axis_b) = (random_unit(&mut rng), random_unit(&mut rng));
        let (q_a, q_b) = (random_rotation(&mut rng), random_rotation(&mut rng));
        let mut cache = PairCache::default();
        for step in 0..400 {
            let t = step as f64;
            let pa = Pose {
                position: DVec3::ZERO,
                rotation: DQuat::from_axis_angle(axis_a, 0.003 * t) * q_a,
            };
            let pb = Pose {
                position: start + velocity * t,
                rotation: DQuat::from_axis_angle(axis_b, 0.004 * t) * q_b,
            };
            let ca = buf_a.pose(&sa, &pa);
            let cb = buf_b.pose(&sb, &pb);
            plain.clear();
            witnessed.clear();
            posed_contacts(&ca, r, &cb, r, &mut s1, &mut plain);
            let held = cache.witness < NO_WITNESS - 1;
            posed_contacts_cached(&ca, r, &cb, r, &mut cache, &mut s2, &mut witnessed);
            assert_eq!(plain, witnessed, "trajectory {trajectories}, step {step}");
            if plain.is_empty() {
                empty_steps += 1;
                witnessed_steps += held as usize;
            } else {
                contact_steps += 1;
                tet_contact_steps += tets as usize;
            }
        }
    }
    assert!(
        contact_steps > 1000,
        "only {contact_steps} steps in contact"
    );
    // Most vertex queries between two tetrahedra are decided by the cache (these bodies
    // turn by 0.2° a step and plough through each other; a resting bed does better).
    assert!(
        tet_contact_steps > 1000 && 2 * s2.cached_queries() > s2.cacheable_queries(),
        "{} of {} vertex queries cached over {tet_contact_steps} touching steps of two \
         tetrahedra",
        s2.cached_queries(),
        s2.cacheable_queries()
    );
    assert!(
        witnessed_steps * 4 > empty_steps,
        "a witness held on {witnessed_steps} of {empty_steps} steps without contact"
    );
}
