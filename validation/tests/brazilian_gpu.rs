//! The Brazilian disc on the GPU backend against the CPU reference, on an adapter
//! (lavapipe in CI). Without one the test skips with a message, unless
//! `KROSSA_REQUIRE_GPU=1` (set by `.ci/run`), where it fails saying an adapter must exist.

mod common;

use krossa_dem::{BackendKind, GpuBackend};
use krossa_validation::run_brazilian;

/// The tiny weak disc (72 elements, σ̄ = 1 MPa, C = 5 MPa; and with 3 rings, 162) through
/// both passes of the two-speed run, its failure, the closed cracks' release and the
/// split, on the device and on the CPU: the same steps, restart, bonds broken, fragments
/// and split, and the peak force within 1e-6 relative (the device is f64 with
/// deterministic reductions; measured 2.8e-11 and 9.8e-12; the issue asks for 1 %). At c3d7812 the two parted on this disc
/// (5828 N on the CPU, 6116 N on the GPU): the GPU's broken-face count kept only the last
/// advance's breaks, and the failure rule, which needs a broken face, missed the failure.
#[test]
fn the_tiny_disc_breaks_the_same_on_the_gpu() {
    if GpuBackend::for_test().is_none() {
        return;
    }
    // The 72-element disc, and the 162-element one (rings 3: 4074.0 N, 31 faces broken).
    for rings in [2, 3] {
        let mut cfg = common::tiny_weak_disc();
        cfg.rings = rings;
        let cpu = run_brazilian(&cfg, |_, _| {}).unwrap();
        cfg.backend = BackendKind::Gpu;
        let gpu = run_brazilian(&cfg, |_, _| {}).unwrap();
        let rel = (gpu.peak_force_n - cpu.peak_force_n).abs() / cpu.peak_force_n;
        eprintln!(
            "rings {rings}: peak CPU {} N, GPU {} N (rel {rel:.2e}); {} steps",
            cpu.peak_force_n, gpu.peak_force_n, cpu.steps
        );
        assert!(
            rel < 1e-6,
            "rings {rings}: CPU {} N, GPU {} N",
            cpu.peak_force_n,
            gpu.peak_force_n
        );
        assert_eq!(
            (cpu.steps, cpu.restarts, cpu.split),
            (gpu.steps, gpu.restarts, gpu.split),
            "rings {rings}"
        );
        assert_eq!(
            (cpu.broken_bonds, cpu.fragments),
            (gpu.broken_bonds, gpu.fragments),
            "rings {rings}"
        );
        assert!(cpu.split && cpu.restarts == 1 && cpu.broken_bonds > 0);
    }
}
