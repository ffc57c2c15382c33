//! Diagnoses the worst elements of generated rocks.
use krossa_geometry::{
    MeshOptions, RockShape, face_adjacency, generate_rock, mesh_convex, radius_ratio,
};

fn main() {
    let mut hist = [0usize; 5];
    let mut bhist = [0usize; 5];
    for seed in 0..200u64 {
        let rock = generate_rock(&RockShape::default(), seed).unwrap();
        let (m, q) = mesh_convex(
            &rock,
            &MeshOptions {
                seed,
                ..Default::default()
            },
        )
        .unwrap();
        let adj = face_adjacency(&m).unwrap();
        let hv: std::collections::HashSet<[u64; 3]> =
            rock.vertices.iter().map(|p| p.map(f64::to_bits)).collect();
        if seed == 0 {
            println!(
                "rock 0: {} hull vertices, {} nodes, {} elements",
                rock.vertices.len(),
                q.nodes,
                q.elements
            );
        }
        for t in 0..m.tets.len() {
            let p = m.tet_points(t);
            let rr = radius_ratio(&p);
            if rr < 0.1 {
                let h = p
                    .iter()
                    .filter(|q| hv.contains(&q.map(f64::to_bits)))
                    .count();
                hist[h] += 1;
                let nb = adj
                    .boundary
                    .iter()
                    .filter(|f| f.element as usize == t)
                    .count();
                bhist[nb] += 1;
                if seed == 0 {
                    println!(
                        "  tet {t} rr {rr:.4} vol {:.3e} boundary faces {nb}",
                        m.tet_volume(t)
                    );
                }
            }
        }
    }
    println!("slivers (<0.1) by number of hull corners: {hist:?}; by boundary faces {bhist:?}");
}
