//! `krossa bench`: element-steps per second of a backend on the benchmark beds (a dense
//! bed of loose tetrahedral elements, a bed of rigid icosahedral hulls, a bed of bonded
//! two-tetrahedron rocks, a chamber-sized bed of 140 bonded rocks of 123 elements) for
//! each requested thread count, with the time per phase of the step; `--backend gpu`:
//! the GPU backend on the same beds and its per-kernel times.

use anyhow::Result;
use krossa_dem::{Backend, BackendKind, CpuBackend, World, scenes};

/// Arguments of `krossa bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Thread counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Cubes per side of the tetrahedra bed (6 n³ elements; 15 → 20,250).
    #[arg(long, default_value_t = 15)]
    pub cubes: usize,
    /// Rocks per side of the hull bed (n³; 8 → 512).
    #[arg(long, default_value_t = 8)]
    pub hulls: usize,
    /// Steps timed per measurement.
    #[arg(long, default_value_t = 20)]
    pub steps: u64,
    /// Measurements per bed and thread count; the fastest is reported (on a shared
    /// machine the fastest is the one least disturbed by other work).
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Rocks per side of the bonded-pairs bed (2 n³ elements; 0: none; 80 → 1,024,000).
    #[arg(long, default_value_t = 10)]
    pub bonded: usize,
    /// Rocks of the chamber-sized bed of bonded rocks (`scenes::rock_bed`: 140 rocks of
    /// `--rock-elements` tetrahedra, the paper's full-feed chamber's 17,220 elements; 0:
    /// none).
    #[arg(long, default_value_t = scenes::PAPER_CHAMBER_ROCKS)]
    pub rocks: usize,
    /// Elements per rock of the rock bed (Table 1's n_b = 123).
    #[arg(long, default_value_t = 123)]
    pub rock_elements: usize,
    /// The backend to measure, `cpu` or `gpu` (`--threads` applies to the CPU only).
    #[arg(long, default_value = "cpu")]
    pub backend: BackendKind,
    /// Also time the bonded-pairs bed at about 1e3, 1e4, 1e5 and 1e6 elements (n = 8, 17,
    /// 37, 80): time per step against element count, whose floor at small counts is the
    /// per-step overhead (launches, synchronisation) that bounds a small chamber.
    #[arg(long)]
    pub scaling: bool,
}

/// Rocks per side of the bonded-pairs beds of `--scaling` (2 n³ elements: 1,024, 9,826,
/// 101,306 and 1,024,000).
const SCALING_SIDES: [usize; 4] = [8, 17, 37, 80];

/// Time per step of the bonded-pairs bed against its element count (`--scaling`), on
/// `backend`: each bed is warmed up for 2 steps, then timed over about 2e7 element-steps
/// (at least 5 steps, at most 50 × `--steps`), the fastest of `--repeat`. A bed the
/// backend refuses (e.g. past a GPU's binding limit) is reported and skipped.
fn scaling(args: &BenchArgs, label: &str, backend: &mut dyn Backend) -> Result<()> {
    println!("{label}: time per step against element count (bonded-pairs bed)");
    println!(
        "{:>10}  {:>12}  {:>16}",
        "elements", "ms/step", "element-steps/s"
    );
    for n in SCALING_SIDES {
        let mut bed = scenes::bonded_pairs_bed(n)?;
        let elements = bed.bodies().len();
        let steps = ((2e7 / elements as f64) as u64).clamp(5, 50 * args.steps.max(1));
        let measured = scenes::measure(&mut bed, backend, 2)
            .map_err(anyhow::Error::from)
            .and_then(|_| fastest(&mut bed, backend, steps, args.repeat));
        match measured {
            Ok(t) => println!(
                "{:>10}  {:>12.4}  {:>16.3e}",
                elements,
                1e3 * t.seconds / t.steps as f64,
                t.element_steps_per_s
            ),
            Err(e) => println!("{elements:>10}  refused: {e}"),
        }
    }
    Ok(())
}

/// The fastest of `repeat` measurements of `steps` steps each.
fn fastest(
    bed: &mut World,
    cpu: &mut dyn Backend,
    steps: u64,
    repeat: usize,
) -> Result<scenes::Throughput> {
    let mut best: Option<scenes::Throughput> = None;
    for _ in 0..repeat.max(1) {
        let t = scenes::measure(bed, cpu, steps)?;
        if best.is_none_or(|b| t.element_steps_per_s > b.element_steps_per_s) {
            best = Some(t);
        }
    }
    best.ok_or_else(|| anyhow::anyhow!("no measurement"))
}

fn report(name: &str, threads: usize, world: &World, t: &scenes::Throughput) {
    let p = t.phases;
    let per = |s: f64| 1e3 * s / p.steps.max(1) as f64;
    println!(
        "{name:<22} threads {threads}  bodies {:>6}  {:>10.3e} element-steps/s  \
         ms/step: integrate {:.2}, broad {:.2}, body contacts {:.2}, wall contacts {:.2}, \
         reduce {:.2}  (contacts {} + {}, candidate pairs {} of which {} touching, dt {:.2e} s)",
        t.bodies,
        t.element_steps_per_s,
        per(p.integrate_s),
        per(p.broad_phase_s),
        per(p.body_contacts_s),
        per(p.wall_contacts_s),
        per(p.reduce_s),
        t.contacts.0,
        t.contacts.1,
        world.state().pairs.pairs.len(),
        world
            .state()
            .pairs
            .ranges
            .iter()
            .filter(|r| r[1] > 0)
            .count(),
        world.config().time_step_s,
    );
}

/// Most elements a bench bed may have (4× the 1,024,000-element bed): a bound on the
/// memory and time a mistyped size would take.
const MAX_BED_ELEMENTS: u128 = 4_096_000;

/// Refuses a bed size over [`MAX_BED_ELEMENTS`], naming the flag.
fn check_sizes(args: &BenchArgs) -> Result<()> {
    let cube = |n: usize| (n as u128).pow(3);
    for (flag, value, elements) in [
        ("--cubes", args.cubes, 6 * cube(args.cubes)),
        ("--hulls", args.hulls, cube(args.hulls)),
        ("--bonded", args.bonded, 2 * cube(args.bonded)),
        (
            "--rocks",
            args.rocks,
            args.rocks as u128 * args.rock_elements as u128,
        ),
    ] {
        if elements > MAX_BED_ELEMENTS {
            anyhow::bail!(
                "{flag} {value}: a bed of {elements} elements; expected at most \
                 {MAX_BED_ELEMENTS} (the 1,024,000-element bed is --bonded 80)"
            );
        }
    }
    Ok(())
}

/// Runs `krossa bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    check_sizes(args)?;
    if args.backend == BackendKind::Gpu {
        return run_gpu(args);
    }
    for &threads in &args.threads {
        let mut cpu = CpuBackend::new(threads)?;
        let mut bed = scenes::tetrahedra_bed(args.cubes, 0.01)?;
        scenes::measure(&mut bed, &mut cpu, 2)?;
        let t = fastest(&mut bed, &mut cpu, args.steps, args.repeat)?;
        report("tetrahedra bed", cpu.threads(), &bed, &t);
        let mut bed = scenes::hull_bed(args.hulls, 0.03, 1)?;
        scenes::settle(&mut bed, &mut cpu, 0.1)?;
        let t = fastest(&mut bed, &mut cpu, 50 * args.steps, args.repeat)?;
        report("icosahedra bed", cpu.threads(), &bed, &t);
        if args.bonded > 0 {
            let mut bed = scenes::bonded_pairs_bed(args.bonded)?;
            scenes::measure(&mut bed, &mut cpu, 2)?;
            let t = fastest(&mut bed, &mut cpu, 50 * args.steps, args.repeat)?;
            report("bonded pairs bed", cpu.threads(), &bed, &t);
        }
        if args.rocks > 0 {
            let mut bed = scenes::rock_bed(args.rocks, args.rock_elements)?;
            scenes::measure(&mut bed, &mut cpu, 2)?;
            let t = fastest(&mut bed, &mut cpu, args.steps, args.repeat)?;
            report("rock bed", cpu.threads(), &bed, &t);
        }
        if args.scaling {
            let label = format!("cpu, {} threads", cpu.threads());
            scaling(args, &label, &mut cpu)?;
        }
    }
    Ok(())
}

#[cfg(not(feature = "gpu"))]
fn run_gpu(_: &BenchArgs) -> Result<()> {
    anyhow::bail!("this krossa was built without the `gpu` feature")
}

/// The device rebuilds of a GPU measurement and their host-timed cost (the rebuild's
/// kernels, its control-block reads, the rest of that step).
#[cfg(feature = "gpu")]
fn rebuild_note(t: &scenes::Throughput) -> String {
    if t.rebuilds == 0 {
        return "no rebuild".into();
    }
    format!(
        "{} rebuilds, {:.3} ms each",
        t.rebuilds,
        1e3 * t.phases.broad_phase_s / t.rebuilds as f64
    )
}

/// The time of each kernel of the step per dispatch on `bed`'s state, one line.
#[cfg(feature = "gpu")]
fn print_kernel_times(gpu: &mut krossa_dem::GpuBackend, bed: &World, steps: u64) -> Result<()> {
    let kernels = gpu.kernel_times(bed, steps.clamp(1, 1000) as u32)?;
    let list: Vec<String> = kernels
        .iter()
        .map(|(k, s)| format!("{k} {:.3}", 1e3 * s))
        .collect();
    println!("{:<22} gpu  ms per dispatch: {}", "", list.join(", "));
    Ok(())
}

/// The GPU backend on the standard beds (the tetrahedra bed as built, the icosahedra bed
/// compacted on the CPU for 0.1 s first, as the CPU bench does, both in their boxes of
/// walls) and on the bonded-pairs bed: element-steps/s, each followed by the time of each
/// kernel per dispatch on that bed.
#[cfg(feature = "gpu")]
fn run_gpu(args: &BenchArgs) -> Result<()> {
    let mut gpu = krossa_dem::GpuBackend::new()?;
    let a = gpu.adapter().clone();
    println!("GPU adapter: {} ({}, {})", a.name, a.backend, a.device_type);
    let mut tetrahedra = scenes::tetrahedra_bed(args.cubes, 0.01)?;
    let mut icosahedra = scenes::hull_bed(args.hulls, 0.03, 1)?;
    scenes::settle(&mut icosahedra, &mut CpuBackend::new(0)?, 0.1)?;
    let mut rocks = (args.rocks > 0)
        .then(|| scenes::rock_bed(args.rocks, args.rock_elements))
        .transpose()?;
    let mut beds = vec![
        ("tetrahedra bed", &mut tetrahedra, args.steps),
        ("icosahedra bed", &mut icosahedra, 50 * args.steps),
    ];
    if let Some(bed) = rocks.as_mut() {
        beds.push(("rock bed", bed, args.steps));
    }
    for (name, bed, steps) in beds {
        scenes::measure(bed, &mut gpu, 2)?;
        let t = fastest(bed, &mut gpu, steps, args.repeat)?;
        let (witnessed, n_pairs) = gpu.witnessed_pairs();
        println!(
            "{name:<22} gpu  bodies {:>7}  {:>10.3e} element-steps/s  ({} steps in {:.3} s, \
             {}, contacts {} + {}, pairs {n_pairs} ({witnessed} with a separating witness), \
             dt {:.2e} s)",
            t.bodies,
            t.element_steps_per_s,
            t.steps,
            t.seconds,
            rebuild_note(&t),
            t.contacts.0,
            t.contacts.1,
            bed.config().time_step_s
        );
        print_kernel_times(&mut gpu, bed, args.steps)?;
    }
    if args.bonded == 0 {
        if args.scaling {
            scaling(args, "gpu", &mut gpu)?;
        }
        return Ok(());
    }
    let mut bed = scenes::bonded_pairs_bed(args.bonded)?;
    scenes::measure(&mut bed, &mut gpu, 2)?;
    let t = fastest(&mut bed, &mut gpu, 50 * args.steps, args.repeat)?;
    println!(
        "{:<22} gpu  bodies {:>7}  {:>10.3e} element-steps/s  ({} steps in {:.3} s, {}, \
         one upload and one read-back per advance, dt {:.2e} s)",
        "bonded pairs bed",
        t.bodies,
        t.element_steps_per_s,
        t.steps,
        t.seconds,
        rebuild_note(&t),
        bed.config().time_step_s
    );
    print_kernel_times(&mut gpu, &bed, args.steps)?;
    if args.scaling {
        scaling(args, "gpu", &mut gpu)?;
    }
    Ok(())
}
