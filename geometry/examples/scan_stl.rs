//! Writes a synthetic laser scan of a rock (the hull of noisy ellipsoid points) as binary
//! STL: `cargo run --release -p krossa-geometry --example scan_stl -- OUT.stl [POINTS]`.
use krossa_geometry::{convex_hull, write_stl};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = args.next().ok_or("usage: scan_stl OUT.stl [POINTS]")?;
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let mut s = 99u64;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let pts: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            let z = 2.0 * next() - 1.0;
            let phi = std::f64::consts::TAU * next();
            let r = (1.0 - z * z).sqrt();
            let bump = 1.0 + 0.08 * (3.0 * phi).sin() * z + 0.004 * (next() - 0.5);
            [
                0.065 * r * phi.cos() * bump,
                0.05 * r * phi.sin() * bump,
                0.04 * z * bump,
            ]
        })
        .collect();
    let hull = convex_hull(&pts, "scan")?;
    write_stl(std::path::Path::new(&out), &hull.to_trimesh())?;
    println!(
        "{out}: {} vertices, {} triangles",
        hull.vertices.len(),
        hull.faces.len()
    );
    Ok(())
}
