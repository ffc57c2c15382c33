//! Diagnoses the worst elements of generated rocks.
use krossa_geometry::{
    MeshOptions, RockShape, face_adjacency, generate_rock, mesh_convex, radius_ratio,
};

fn main() {
    let n: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    for seed in 0..n {
        let rock = generate_rock(&RockShape::default(), seed).unwrap();
        let (m, _) = mesh_convex(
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
        for t in 0..m.tets.len() {
            let p = m.tet_points(t);
            let rr = radius_ratio(&p);
            if rr < 0.1 {
                let bf: Vec<_> = adj
                    .boundary
                    .iter()
                    .filter(|f| f.element as usize == t)
                    .collect();
                let ang = if bf.len() == 2 {
                    let (a, b) = (bf[0].normal, bf[1].normal);
                    (a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
                        .clamp(-1.0, 1.0)
                        .acos()
                        .to_degrees()
                } else {
                    f64::NAN
                };
                let tet = m.tets[t];
                // Interior edge: the pair of nodes not both on one boundary face... report ring sizes of all 6 edges.
                let rings: Vec<usize> = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
                    .iter()
                    .map(|&(i, j)| {
                        m.tets
                            .iter()
                            .filter(|s| s.contains(&tet[i]) && s.contains(&tet[j]))
                            .count()
                    })
                    .collect();
                let hull_corners = p
                    .iter()
                    .filter(|q| hv.contains(&q.map(f64::to_bits)))
                    .count();
                println!(
                    "seed {seed} tet {t} rr {rr:.4} hull corners {hull_corners} boundary faces {} normal angle {ang:.1} deg, edge rings {rings:?}, nodes {} elements {}",
                    bf.len(),
                    m.nodes.len(),
                    m.tets.len()
                );
            }
        }
    }
}
