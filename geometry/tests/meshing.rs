//! Meshing of generated rocks: validity, volumes, adjacency, quality, dilation, determinism.

use krossa_geometry::{
    ConvexPolyhedron, GeometryError, MassProperties, MeshOptions, RockShape, convex_hull, dilate,
    face_adjacency, generate_rock, mesh_convex, radius_ratio, tetrahedron_mass_properties,
};

fn mesh_of(
    seed: u64,
) -> (
    ConvexPolyhedron,
    krossa_geometry::TetMesh,
    krossa_geometry::MeshQuality,
) {
    let rock = generate_rock(&RockShape::default(), seed).unwrap();
    let (mesh, q) = mesh_convex(
        &rock,
        &MeshOptions {
            seed,
            ..Default::default()
        },
    )
    .unwrap();
    (rock, mesh, q)
}

/// 200 generated 100 mm rocks at l_e = 0.22: no inverted element, volumes sum to the hull
/// volume to 1e-9 relative (the mesh tiles the hull; only round-off differs), every
/// interior face shared by exactly two elements and boundary faces by one (face_adjacency
/// errors on a third use), the boundary is a closed surface with V − E + F = 2 whose area
/// equals the hull's (1e-9), and the minimum radius ratio is ≥ 0.1 on every rock (the
/// issue's target; the mesher's repair target is 0.12). Median element count and l_e are
/// pinned loosely (the volume definition bounds N ≤ l_e⁻³ = 94).
#[test]
fn generated_rocks_mesh_validly() {
    let mut counts = Vec::new();
    let mut sizes = Vec::new();
    let mut worst = f64::INFINITY;
    for seed in 0..200 {
        let (rock, mesh, q) = mesh_of(seed);
        mesh.validate().unwrap();
        let hull_v = rock.mass_properties().unwrap().volume_m3;
        assert!(
            (mesh.volume() - hull_v).abs() <= 1e-9 * hull_v,
            "seed {seed}"
        );
        assert!(q.relative_volume_error <= 1e-9);
        let adj = face_adjacency(&mesh).unwrap();
        assert_eq!(
            4 * mesh.tets.len(),
            2 * adj.shared.len() + adj.boundary.len(),
            "seed {seed}"
        );
        assert_eq!(adj.boundary_euler_characteristic(), 2, "seed {seed}");
        let hull_area: f64 = rock
            .faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| nalgebra::Vector3::from(rock.vertices[i as usize]));
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .sum();
        let boundary_area: f64 = adj.boundary.iter().map(|f| f.area_m2).sum();
        assert!(
            (boundary_area / hull_area - 1.0).abs() < 1e-9,
            "seed {seed}"
        );
        // Shared-face normals point from elements[0] into elements[1]: the far corner of
        // elements[1] lies on the positive side.
        for f in &adj.shared {
            let far = mesh.tets[f.elements[1] as usize]
                .into_iter()
                .find(|v| !f.nodes.contains(v))
                .unwrap();
            let p0 = mesh.nodes[f.nodes[0] as usize];
            let pf = mesh.nodes[far as usize];
            let d: f64 = (0..3).map(|k| (pf[k] - p0[k]) * f.normal[k]).sum();
            assert!(d > 0.0);
        }
        worst = worst.min(q.min_radius_ratio);
        counts.push(q.elements);
        sizes.push(q.mean_relative_element_size);
    }
    assert!(worst >= 0.1, "min radius ratio {worst}");
    counts.sort_unstable();
    sizes.sort_by(f64::total_cmp);
    let median = counts[counts.len() / 2];
    assert!((50..=94).contains(&median), "median elements {median}");
    let median_le = sizes[sizes.len() / 2];
    assert!(
        (median_le / 0.22 - 1.0).abs() < 0.1,
        "median l_e {median_le}"
    );
}

/// Same rock and seed → identical mesh; different seed → different rock.
#[test]
fn meshing_is_reproducible() {
    let (r1, m1, _) = mesh_of(11);
    let (r2, m2, _) = mesh_of(11);
    assert_eq!(r1, r2);
    assert_eq!(m1, m2);
    let (r3, _, _) = mesh_of(12);
    assert_ne!(r1, r3);
}

/// Mass properties of the mesh (sum of element tetrahedra) equal the hull's (volume,
/// centroid, inertia) to 1e-9 relative: two decompositions of one solid.
#[test]
fn element_mass_properties_sum_to_hull() {
    let (rock, mesh, _) = mesh_of(3);
    let parts: Vec<MassProperties> = (0..mesh.tets.len())
        .map(|t| tetrahedron_mass_properties(&mesh.tet_points(t)))
        .collect();
    let whole = MassProperties::combine(&parts).unwrap();
    let hull = rock.mass_properties().unwrap();
    assert!((whole.volume_m3 / hull.volume_m3 - 1.0).abs() < 1e-9);
    assert!((whole.centroid_m - hull.centroid_m).norm() < 1e-9 * 0.1);
    let scale = hull.inertia_per_density_m5.norm();
    assert!((whole.inertia_per_density_m5 - hull.inertia_per_density_m5).norm() < 1e-9 * scale);
}

/// Dilation of a generated mesh at r_d = 0.5 mm works (inradii of a 100 mm rock's elements
/// are mm-sized); at r_d larger than the smallest inradius it is an error naming that element.
#[test]
fn dilation_of_generated_mesh() {
    let (_, mesh, _) = mesh_of(4);
    let cores = dilate(&mesh, 0.0005).unwrap();
    assert_eq!(cores.len(), mesh.tets.len());
    let (thin, r_min) = cores
        .iter()
        .enumerate()
        .map(|(i, c)| (i, c.inradius_m))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert!(r_min > 0.0005);
    match dilate(&mesh, r_min) {
        Err(GeometryError::ElementTooThin { element, .. }) => assert_eq!(element, thin),
        other => panic!("expected ElementTooThin, got {other:?}"),
    }
    // Core volume ratio ((r − r_d)/r)³ for every element.
    for (t, c) in cores.iter().enumerate() {
        let f = (c.inradius_m - 0.0005) / c.inradius_m;
        let v = krossa_geometry::signed_tet_volume(c.core[0], c.core[1], c.core[2], c.core[3]);
        assert!((v / mesh.tet_volume(t) - f.powi(3)).abs() < 1e-9);
    }
}

/// The cube (8 corners; its Delaunay is degenerate: cospherical corners) meshes validly,
/// with volume 1 and all elements above the radius-ratio floor; bad sizes are errors.
#[test]
fn cube_and_bad_sizes() {
    let mut pts = Vec::new();
    for i in 0..8 {
        pts.push([
            (i & 1) as f64 * 0.1,
            ((i >> 1) & 1) as f64 * 0.1,
            ((i >> 2) & 1) as f64 * 0.1,
        ]);
    }
    let hull = convex_hull(&pts, "cube").unwrap();
    let (mesh, q) = mesh_convex(&hull, &MeshOptions::default()).unwrap();
    mesh.validate().unwrap();
    assert!((q.volume_m3 - 1e-3).abs() < 1e-18);
    assert!(q.min_radius_ratio >= 0.1, "{}", q.min_radius_ratio);
    for t in 0..mesh.tets.len() {
        assert!(radius_ratio(&mesh.tet_points(t)) > 0.0);
    }
    for le in [0.0, -0.1, 1.0, 1.5, f64::NAN] {
        let e = mesh_convex(
            &hull,
            &MeshOptions {
                relative_element_size: le,
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("relative_element_size"), "{e}");
    }
}
