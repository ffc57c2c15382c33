//! Meshing to a target element count (`mesh_convex_to_count`): the paper's n_b = 123 per
//! 100 mm rock, and coarser and finer counts, met within ±10 % with the mesher's quality
//! guarantees; determinism; errors that name the parameter.

use krossa_geometry::{
    ELEMENT_COUNT_TOLERANCE, GeometryError, MeshOptions, RockShape, dilate, face_adjacency,
    generate_rock, mesh_convex_to_count, mesh_many_to_count,
};

/// The rocks the crusher feeds: 100 mm sieve size, default shape spread.
fn rock(seed: u64) -> krossa_geometry::ConvexPolyhedron {
    generate_rock(
        &RockShape {
            sieve_size_m: 0.1,
            ..RockShape::default()
        },
        seed,
    )
    .unwrap()
}

fn options(seed: u64) -> MeshOptions {
    MeshOptions {
        seed,
        min_inradius_m: 0.0005,
        ..MeshOptions::default()
    }
}

/// For generated 100 mm rocks, N = 40, 123 (the paper's) and 200 are met within ±10 %;
/// every mesh is valid (positive elements, volumes sum to the hull's to 1e-9, faces shared
/// by at most two elements), passes the radius-ratio floor 0.1 and dilates by r_d = 0.5 mm
/// (every inradius above it). Both l_e readings are reported and the edge reading is the
/// larger (real elements are not regular). (N = 300 is met too, but at r_d = 0.5 mm some
/// rocks then have an element thinner than r_d, and each takes tens of seconds: see the
/// `count_stats` example.)
#[test]
fn counts_are_met_within_ten_percent() {
    let mut worst_miss: f64 = 0.0;
    // N = 200 costs seconds a rock in the test profile: two rocks.
    let cases = (0..6)
        .flat_map(|seed| [(seed, 40), (seed, 123)])
        .chain([(0, 200), (1, 200)]);
    for (seed, n) in cases {
        let hull = rock(seed);
        let hull_v = hull.mass_properties().unwrap().volume_m3;
        {
            let c = mesh_convex_to_count(&hull, n, &options(seed))
                .unwrap_or_else(|e| panic!("seed {seed} N {n}: {e}"));
            let q = &c.quality;
            let miss = c.relative_count_error().abs();
            assert!(
                miss <= ELEMENT_COUNT_TOLERANCE,
                "seed {seed} N {n}: {} elements",
                q.elements
            );
            worst_miss = worst_miss.max(miss);
            assert_eq!(q.elements, c.mesh.tets.len());
            assert_eq!(c.requested_elements, n);
            assert!(
                c.tries >= 1 && c.tries <= 14,
                "seed {seed} N {n}: {} tries",
                c.tries
            );
            c.mesh.validate().unwrap();
            assert!(
                (c.mesh.volume() - hull_v).abs() <= 1e-9 * hull_v,
                "seed {seed} N {n}"
            );
            let adj = face_adjacency(&c.mesh).unwrap();
            assert_eq!(
                4 * c.mesh.tets.len(),
                2 * adj.shared.len() + adj.boundary.len()
            );
            assert!(
                q.min_radius_ratio >= 0.1,
                "seed {seed} N {n}: min radius ratio {}",
                q.min_radius_ratio
            );
            let cores = dilate(&c.mesh, 0.0005).unwrap();
            assert!(cores.iter().all(|k| k.inradius_m > 0.0005));
            assert!(q.mean_relative_element_size > 0.0);
            assert!(q.mean_relative_edge_diameter > q.mean_relative_element_size);
        }
    }
    // The search aims at the count, not just the band: on these rocks it lands close.
    assert!(
        worst_miss <= 0.08,
        "worst relative count error {worst_miss}"
    );
}

/// Same hull, count and seed → the same mesh, bit for bit, and the same search.
#[test]
fn count_meshing_is_deterministic() {
    let hull = rock(21);
    let a = mesh_convex_to_count(&hull, 123, &options(21)).unwrap();
    let b = mesh_convex_to_count(&hull, 123, &options(21)).unwrap();
    assert_eq!(a, b);
    let c = mesh_convex_to_count(&hull, 123, &options(22)).unwrap();
    assert_ne!(a.mesh, c.mesh, "the lattice seed changes the mesh");
}

/// `mesh_many_to_count` on 1 and 2 threads gives the same meshes, each equal to the
/// one-rock call with seed `seed + i`.
#[test]
fn many_rocks_to_count_whatever_the_thread_count() {
    let rocks: Vec<_> = (30..33).map(rock).collect();
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| mesh_many_to_count(&rocks, 123, &options(30)))
            .into_iter()
            .map(Result::unwrap)
            .collect::<Vec<_>>()
    };
    let one = on(1);
    assert_eq!(one, on(2));
    for (i, m) in one.iter().enumerate() {
        assert_eq!(
            *m,
            mesh_convex_to_count(&rocks[i], 123, &options(30 + i as u64)).unwrap()
        );
    }
}

/// N = 0 and N above the maximum are parameter errors naming `elements`; a count below
/// what the hull's vertices alone give is unreachable, with the nearest count found.
#[test]
fn bad_counts_are_named_errors() {
    let hull = rock(3);
    for n in [0, krossa_geometry::MAX_ELEMENT_COUNT + 1] {
        match mesh_convex_to_count(&hull, n, &options(3)) {
            Err(
                e @ GeometryError::InvalidParameter {
                    name: "elements", ..
                },
            ) => {
                assert!(e.to_string().starts_with("elements = "), "{e}");
            }
            other => panic!("N = {n}: expected InvalidParameter, got {other:?}"),
        }
    }
    match mesh_convex_to_count(&hull, 3, &options(3)) {
        Err(
            e @ GeometryError::ElementCountUnreachable {
                requested: 3,
                nearest,
                ..
            },
        ) => {
            assert!(nearest > 3);
            let msg = e.to_string();
            assert!(msg.starts_with("elements = 3 is not reachable"), "{msg}");
            assert!(msg.contains(&format!("{nearest} elements")), "{msg}");
        }
        other => panic!("N = 3: expected ElementCountUnreachable, got {other:?}"),
    }
}
