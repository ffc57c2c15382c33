//! Face bonds on meshed rocks: rigid motion is force free, bond forces conserve momentum,
//! the set-level work of separation, snap-back counting, the contact filter, thread-count
//! determinism, fragments and the size distribution.

mod common;

use common::{jitter, kuhn_box};
use glam::{DQuat, DVec3};
use krossa_fracture::{
    BodyState, BodyStates, BondMaterial, BondSet, BondedRock, BreakableRock, FragmentTracker,
    SpringLaw, size_distribution,
};
use krossa_geometry::TetMesh;

const R_D: f64 = 0.5e-3;
const RHO: f64 = 2700.0;

struct Scene {
    rock: BreakableRock,
    bonds: BondSet,
    states: Vec<BodyState>,
}

fn scene(mesh: &TetMesh, law: SpringLaw) -> Scene {
    let rock = BreakableRock::from_mesh(mesh, RHO).unwrap();
    let frames = rock.element_frames_mesh();
    let bonds = BondSet::build(
        law,
        &[BondedRock {
            mesh,
            first_element: 0,
            frames: &frames,
        }],
    )
    .unwrap();
    let rest = BodyState {
        position_m: rock.centre_of_mass_mesh_m,
        orientation: DQuat::IDENTITY,
        velocity_m_s: DVec3::ZERO,
        angular_velocity_rad_s: DVec3::ZERO,
    };
    let states = rock.break_into_elements(&rest);
    Scene {
        rock,
        bonds,
        states,
    }
}

fn law(edit: impl FnOnce(&mut BondMaterial)) -> SpringLaw {
    let mut m = BondMaterial::paper_table1();
    edit(&mut m);
    m.spring_law(R_D).unwrap()
}

struct Soa {
    x: Vec<DVec3>,
    q: Vec<DQuat>,
    v: Vec<DVec3>,
    w: Vec<DVec3>,
}

fn soa(states: &[BodyState]) -> Soa {
    Soa {
        x: states.iter().map(|s| s.position_m).collect(),
        q: states.iter().map(|s| s.orientation).collect(),
        v: states.iter().map(|s| s.velocity_m_s).collect(),
        w: states.iter().map(|s| s.angular_velocity_rad_s).collect(),
    }
}

fn forces(
    bonds: &mut BondSet,
    s: &Soa,
) -> (Vec<DVec3>, Vec<DVec3>, krossa_fracture::BondStepReport) {
    let n = s.x.len();
    let (mut f, mut t) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    let report = bonds
        .accumulate(
            &BodyStates {
                positions_m: &s.x,
                orientations: &s.q,
                velocities_m_s: &s.v,
                angular_velocities_rad_s: &s.w,
            },
            &mut f,
            &mut t,
        )
        .unwrap();
    (f, t, report)
}

/// A jittered 3×3×3-cell rock (162 elements) moved rigidly to an arbitrary pose and
/// velocity field: every material-point pair still coincides and the relative velocity
/// is zero, so all bond forces and torques vanish to round-off (the force of one spring at
/// an opening of a few ulps of the m-scale coordinates, k · |x| · 1e-14) and no spring is
/// damaged.
#[test]
fn rigid_motion_is_force_free() {
    let h = 0.02;
    let mut mesh = kuhn_box([3, 3, 3], h, [0.1, -0.2, 0.3]);
    jitter(&mut mesh, h, 0.12, 7);
    let mut sc = scene(&mesh, law(|_| {}));
    let pose = BodyState {
        position_m: DVec3::new(1.0, 2.0, -0.5),
        orientation: DQuat::from_euler(glam::EulerRot::ZYX, 0.9, -0.4, 2.1),
        velocity_m_s: DVec3::new(3.0, -1.0, 0.5),
        angular_velocity_rad_s: DVec3::new(20.0, -5.0, 12.0),
    };
    let s = soa(&sc.rock.break_into_elements(&pose));
    let (f, t, report) = forces(&mut sc.bonds, &s);
    let x_max = s.x.iter().map(|x| x.length()).fold(0.0, f64::max);
    let round_off = sc.bonds.max_spring_stiffness_n_m() * x_max * 1e-14;
    let worst = f.iter().chain(&t).map(|v| v.length()).fold(0.0, f64::max);
    assert!(
        worst < round_off,
        "worst {worst:e} vs round-off {round_off:e}"
    );
    assert_eq!(
        (
            report.onsets,
            report.energy_cap_onsets,
            report.damage_breaks
        ),
        (0, 0, 0)
    );
    assert!(sc.states.len() == 162 && sc.bonds.faces().len() > 250);
}

/// Random small element perturbations (positions, rotations, velocities): the bond forces
/// sum to zero (Newton's third law, 1e-12 of the largest force) and, with K_s = K_n and
/// no damping, so does their total moment about the origin (the elastic force of a spring
/// is parallel to its u, to 1e-9 of the largest moment).
#[test]
fn bond_forces_conserve_momentum() {
    let h = 0.02;
    let mesh = kuhn_box([2, 2, 2], h, [0.0; 3]);
    let mut sc = scene(&mesh, law(|m| m.damping_beta_s = 0.0));
    let mut s = soa(&sc.states);
    for (e, ((x, q), v)) in s.x.iter_mut().zip(&mut s.q).zip(&mut s.v).enumerate() {
        let a = e as f64;
        *x += DVec3::new((a * 1.3).sin(), (a * 0.7).cos(), (a * 2.1).sin()) * 3e-6;
        *q =
            (DQuat::from_scaled_axis(DVec3::new((a * 0.5).cos(), (a * 1.9).sin(), a.sin()) * 2e-4)
                * *q)
                .normalize();
        *v = DVec3::new(a.cos(), a.sin(), 0.3) * 0.01;
    }
    let (f, t, report) = forces(&mut sc.bonds, &s);
    assert_eq!(report.onsets, 0, "stay elastic");
    let fmax = f.iter().map(|v| v.length()).fold(0.0, f64::max);
    let sum: DVec3 = f.iter().sum();
    assert!(fmax > 0.0 && sum.length() < 1e-12 * fmax * f.len() as f64);
    let moment: DVec3 =
        s.x.iter()
            .zip(&f)
            .zip(&t)
            .map(|((x, f), t)| x.cross(*f) + *t)
            .sum();
    let mmax =
        s.x.iter()
            .zip(&f)
            .map(|(x, f)| x.cross(*f).length())
            .fold(0.0, f64::max);
    assert!(moment.length() < 1e-9 * mmax, "{moment:?} vs {mmax:e}");
}

fn two_tets() -> TetMesh {
    TetMesh {
        nodes: vec![
            [0.0, 0.0, 0.0],
            [0.02, 0.0, 0.0],
            [0.0, 0.02, 0.0],
            [0.0, 0.0, 0.02],
            [0.02, 0.02, 0.02],
        ],
        tets: vec![[0, 1, 2, 3], [4, 1, 3, 2]],
    }
}

/// Two tetrahedra sharing one face, element b pulled quasi-statically along the face
/// normal (displacement control, damping off): the work `Σ F_b · Δx_b` equals
/// `3 A_i G_Ic = A_F G_Ic` to 1%, the face breaks, the pair stops being bonded.
#[test]
fn set_level_mode_one_work() {
    let mut sc = scene(&two_tets(), law(|m| m.damping_beta_s = 0.0));
    let n = DVec3::ONE.normalize();
    let area = 3f64.sqrt() / 2.0 * 0.02f64.powi(2);
    let mut s = soa(&sc.states);
    let x0 = s.x[1];
    assert!(sc.bonds.is_bonded(0, 1) && sc.bonds.is_bonded(1, 0));
    let steps = 20_000;
    let du = 1.5 * 66.7e-6 / steps as f64;
    let mut work = 0.0;
    let mut prev = 0.0;
    let mut broken_at = None;
    for k in 1..=steps {
        s.x[1] = x0 + n * (du * k as f64);
        let (f, _, report) = forces(&mut sc.bonds, &s);
        let fb = f[1].dot(n);
        work += 0.5 * (prev + fb) * du;
        prev = fb;
        if !report.broken_faces.is_empty() {
            broken_at = Some(k);
        }
    }
    // Opening pulls b back towards a: F_b · n < 0, so the work done *by the load* is −W.
    let rel = (-work - area * 200.0).abs() / (area * 200.0);
    assert!(rel < 0.01, "W = {} J, expected {} J", -work, area * 200.0);
    assert!(broken_at.is_some());
    assert!(!sc.bonds.is_bonded(0, 1));
    assert_eq!(sc.bonds.totals().broken_faces, 1);
    assert_eq!(sc.bonds.element_stiffness_n_m(), vec![0.0, 0.0]);
}

/// The compression of the closed-crack tests (Pa): 20 MPa across the face.
const SQUEEZE_PA: f64 = 20e6;

/// The two-tet face without damping, `closed_cracks` as given, b's position `x0` at rest,
/// the face normal `n`, a tangent `t`, and the normal opening `u_n` of a
/// [`SQUEEZE_PA`] compression; the tests shear it along `t` from there.
struct Squeeze {
    sc: Scene,
    s: Soa,
    x0: DVec3,
    n: DVec3,
    t: DVec3,
    u_n: f64,
}

fn squeeze(closed_cracks: bool) -> Squeeze {
    let sc = scene(
        &two_tets(),
        law(|m| {
            m.damping_beta_s = 0.0;
            m.closed_cracks = closed_cracks;
        }),
    );
    let u_n = -SQUEEZE_PA / sc.bonds.law().k_n_pa_m;
    let s = soa(&sc.states);
    let x0 = s.x[1];
    let n = DVec3::ONE.normalize();
    Squeeze {
        sc,
        s,
        x0,
        n,
        t: n.any_orthonormal_vector(),
        u_n,
    }
}

/// A face that breaks while compressed (Table 1, p = 20 MPa across it, then sheared past
/// its capped Mohr-Coulomb onset): the normal force on b stays the compression's through
/// the break (1e-9: no jump when the springs break), the pair stays off the contact list
/// (bonded, for the contact filter) while closed and moved less than ½√A_i, and is released
/// (once, in the report, then no longer evaluated: zero force) when pulled open.
#[test]
fn a_crack_broken_closed_keeps_pushing_until_it_opens() {
    let Squeeze {
        mut sc,
        mut s,
        x0,
        n,
        t,
        u_n,
    } = squeeze(true);
    let area = 3f64.sqrt() / 2.0 * 0.02f64.powi(2);
    let p = SQUEEZE_PA;
    let mut broke_at = None;
    for k in 1..=2000 {
        s.x[1] = x0 + n * u_n + t * (0.5e-6 * k as f64);
        let (f, _, report) = forces(&mut sc.bonds, &s);
        // The compression's normal force on b, +p A_F along n, before and after the break.
        let normal = f[1].dot(n);
        assert!(
            (normal - p * area).abs() <= 1e-9 * p * area,
            "step {k}: {normal}"
        );
        assert!(
            report.released_faces.is_empty(),
            "step {k}: released while closed"
        );
        if !report.broken_faces.is_empty() {
            broke_at = Some(k);
        }
    }
    assert!(broke_at.is_some(), "the face broke under compression");
    assert!(sc.bonds.is_face_broken(0) && !sc.bonds.is_face_released(0));
    assert!(
        sc.bonds.is_bonded(0, 1),
        "a closed crack stays off the contact list"
    );
    // Pulled open (every spring at u_n > 0): released, once.
    s.x[1] = x0 + n * 1e-6 + t * 1e-3;
    let (f, _, report) = forces(&mut sc.bonds, &s);
    assert_eq!(report.released_faces, vec![0]);
    assert_eq!(f[1], DVec3::ZERO);
    assert!(sc.bonds.is_face_released(0) && !sc.bonds.is_bonded(0, 1));
    s.x[1] = x0 + n * u_n;
    let (f, _, report) = forces(&mut sc.bonds, &s);
    assert!(report.released_faces.is_empty());
    assert_eq!(f[1], DVec3::ZERO, "a released face is no longer evaluated");
    assert_eq!(sc.bonds.element_stiffness_n_m(), vec![0.0, 0.0]);
}

/// Without closed cracks (`closed_cracks = false`, the crusher scenarios' choice) the same
/// compressed face is released in the step it breaks, and its springs push no more.
#[test]
fn without_closed_cracks_a_broken_face_goes_to_the_contacts_at_once() {
    let Squeeze {
        mut sc,
        mut s,
        x0,
        n,
        t,
        u_n,
    } = squeeze(false);
    let mut broke = false;
    for k in 1..=2000 {
        s.x[1] = x0 + n * u_n + t * (0.5e-6 * k as f64);
        let (f, _, report) = forces(&mut sc.bonds, &s);
        if !report.broken_faces.is_empty() {
            assert_eq!(report.released_faces, vec![0], "step {k}");
            assert_eq!(f[1], DVec3::ZERO, "step {k}: no push at the break");
            broke = true;
            break;
        }
        assert!(report.released_faces.is_empty());
    }
    assert!(broke && !sc.bonds.is_bonded(0, 1));
}

/// Table 1 in pure shear at the set level (C = 30 MPa lies above the energy cap of
/// 21.2 MPa): the energy cap sets all three onsets, counted in the step reports and the
/// totals by cause; the springs then soften and break by damage, and the face bond breaks.
#[test]
fn energy_cap_onsets_are_counted() {
    let mut sc = scene(&two_tets(), law(|_| {}));
    let n = DVec3::ONE.normalize();
    let t = n.any_orthonormal_vector();
    let mut s = soa(&sc.states);
    let x0 = s.x[1];
    let mut capped = 0;
    for k in 1..=600 {
        s.x[1] = x0 + t * (0.5e-6 * k as f64);
        capped += forces(&mut sc.bonds, &s).2.energy_cap_onsets;
    }
    let totals = sc.bonds.totals();
    assert_eq!(capped, 3);
    assert_eq!(
        (
            totals.onsets,
            totals.energy_cap_onsets,
            totals.tension_onsets,
            totals.shear_onsets
        ),
        (3, 3, 0, 0)
    );
    assert_eq!(totals.damage_breaks, 3);
    assert!(!sc.bonds.is_bonded(0, 1));
}

/// 8×8×8 cells (3072 elements, above the parallel threshold): one rayon thread and two
/// give bit-identical forces, torques and damage after several damaging steps.
#[test]
fn thread_count_determinism() {
    let h = 0.01;
    let mesh = kuhn_box([8, 8, 8], h, [0.0; 3]);
    let base = scene(&mesh, law(|_| {}));
    assert!(base.bonds.faces().len() >= krossa_fracture::PARALLEL_MIN_FACES);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut bonds = base.bonds.clone();
            let mut s = soa(&base.states);
            let mut out = Vec::new();
            for step in 1..=5 {
                for (e, x) in s.x.iter_mut().enumerate() {
                    let a = e as f64 + step as f64;
                    *x += DVec3::new(a.sin(), (1.7 * a).cos(), (0.3 * a).sin()) * 8e-6;
                }
                let (f, t, _) = forces(&mut bonds, &s);
                out.push((f, t));
            }
            (out, bonds.spring_states().to_vec(), bonds.totals())
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a.2.onsets > 0, "the scene must damage springs");
    assert_eq!(a.2, b.2);
    assert_eq!(a.1, b.1);
    for ((fa, ta), (fb, tb)) in a.0.iter().zip(&b.0) {
        assert!(
            fa.iter()
                .zip(fb)
                .all(|(x, y)| x.to_array().map(f64::to_bits) == y.to_array().map(f64::to_bits))
        );
        assert!(
            ta.iter()
                .zip(tb)
                .all(|(x, y)| x.to_array().map(f64::to_bits) == y.to_array().map(f64::to_bits))
        );
    }
}

/// `element_max_damage` equals the largest spring damage over the faces that name the
/// element (found by scanning every face, not through the element's face slots), on a
/// 2×2×2-cell rock (48 elements) shaken until springs soften and some break; 0 for an
/// index past the set.
#[test]
fn element_max_damage_is_the_largest_over_its_springs() {
    let mut sc = scene(&kuhn_box([2, 2, 2], 0.01, [0.0; 3]), law(|_| {}));
    let mut s = soa(&sc.states);
    for step in 1..=6 {
        for (e, x) in s.x.iter_mut().enumerate() {
            let a = e as f64 + step as f64;
            *x += DVec3::new(a.sin(), (1.7 * a).cos(), (0.3 * a).sin()) * 8e-6;
        }
        forces(&mut sc.bonds, &s);
    }
    let n = sc.bonds.element_count();
    let mut expected = vec![0.0f64; n];
    for (face, springs) in sc.bonds.faces().iter().zip(sc.bonds.spring_states()) {
        let d = springs.iter().map(|sp| sp.damage).fold(0.0, f64::max);
        for e in face.elements {
            expected[e as usize] = expected[e as usize].max(d);
        }
    }
    let got: Vec<f64> = (0..n).map(|e| sc.bonds.element_max_damage(e)).collect();
    assert_eq!(got, expected);
    assert!(got.iter().any(|&d| d > 0.0 && d < 1.0), "{got:?}");
    assert_eq!(sc.bonds.element_max_damage(n), 0.0);
}

/// A 4×4×4-cell unit cube (384 elements); the half x > 0.5 is pulled off in +x until every
/// bond across the plane has broken: exactly the plane's faces break (4·4·2 = 32), two
/// fragments of half the mass each (1e-12), sieve size 1 m for both (halves are
/// 1 × 1 × 0.5, so the second box side is 1; 1e-9), and the PSD is one point at 1 m.
#[test]
fn cube_split_gives_two_fragments() {
    let mesh = kuhn_box([4, 4, 4], 0.25, [0.0; 3]);
    let mut sc = scene(&mesh, law(|m| m.damping_beta_s = 0.0));
    let masses: Vec<f64> = sc.rock.elements.iter().map(|e| e.mass_kg).collect();
    let mut tracker = FragmentTracker::new(&sc.bonds, &masses).unwrap();
    assert_eq!(tracker.fragment_count(&sc.bonds), 1);
    let mut s = soa(&sc.states);
    let right: Vec<bool> = s.x.iter().map(|x| x.x > 0.5).collect();
    let x0 = s.x.clone();
    let mut broken = 0;
    for k in 1..=200 {
        for e in 0..s.x.len() {
            if right[e] {
                s.x[e] = x0[e] + DVec3::X * (1e-6 * k as f64);
            }
        }
        let report = forces(&mut sc.bonds, &s).2;
        broken += report.broken_faces.len();
        tracker.on_faces_broken(&sc.bonds, &report.broken_faces);
    }
    assert_eq!(broken, 32);
    let frags = tracker.fragments(&sc.bonds);
    assert_eq!(frags.len(), 2);
    let total: f64 = masses.iter().sum();
    assert!((total - RHO).abs() < 1e-9);
    for f in &frags {
        assert!((f.mass_kg - total / 2.0).abs() < 1e-12 * total);
        assert_eq!(f.elements.len(), 192);
        let side = right[f.elements[0] as usize];
        assert!(f.elements.iter().all(|&e| right[e as usize] == side));
    }
    let a = frags[0].elements[0];
    let b = frags[1].elements[0];
    assert_eq!(tracker.fragment_of(&sc.bonds, a), Some(frags[0].id));
    assert_eq!(tracker.fragment_of(&sc.bonds, b), Some(frags[1].id));
    let sizes = tracker.sizes(&sc.bonds, &s.x, &s.q).unwrap();
    for z in &sizes {
        assert!((z.sieve_size_m - 1.0).abs() < 1e-9, "{z:?}");
        assert!((z.box_extents_m[2] - 0.5).abs() < 1e-9, "{z:?}");
    }
    let psd = size_distribution(&sizes);
    assert_eq!(psd.len(), 1);
    assert!((psd[0].size_m - 1.0).abs() < 1e-9 && psd[0].passing_mass_fraction == 1.0);
    // Bonds inside each half are intact, across the plane are not.
    for face in sc.bonds.faces() {
        let [p, q] = face.elements;
        let across = right[p as usize] != right[q as usize];
        assert_eq!(sc.bonds.is_bonded(p, q), !across);
    }
}

/// Two rocks in one set: elements numbered from their offsets, no bond between rocks, one
/// fragment each; overlapping ranges are refused.
#[test]
fn several_rocks() {
    let m1 = kuhn_box([1, 1, 1], 0.02, [0.0; 3]);
    let m2 = kuhn_box([2, 1, 1], 0.02, [1.0, 0.0, 0.0]);
    let (r1, r2) = (
        BreakableRock::from_mesh(&m1, RHO).unwrap(),
        BreakableRock::from_mesh(&m2, RHO).unwrap(),
    );
    let (f1, f2) = (r1.element_frames_mesh(), r2.element_frames_mesh());
    let pair = |second: u32| {
        [
            BondedRock {
                mesh: &m1,
                first_element: 10,
                frames: &f1,
            },
            BondedRock {
                mesh: &m2,
                first_element: second,
                frames: &f2,
            },
        ]
    };
    let rocks = pair(16);
    let bonds = BondSet::build(law(|_| {}), &rocks).unwrap();
    assert_eq!(bonds.element_count(), 28);
    assert!(!bonds.element_in_rock(3) && bonds.element_in_rock(10) && bonds.element_in_rock(27));
    assert!(
        bonds
            .bonded_pairs()
            .all(|(a, b)| (a < 16) == (b < 16) && a >= 10)
    );
    let masses = vec![1.0; 28];
    let mut tracker = FragmentTracker::new(&bonds, &masses).unwrap();
    let frags = tracker.fragments(&bonds);
    assert_eq!(
        frags
            .iter()
            .map(|f| (f.id, f.elements.len()))
            .collect::<Vec<_>>(),
        vec![(10, 6), (16, 12)]
    );
    let overlapping = pair(12);
    assert!(BondSet::build(law(|_| {}), &overlapping).is_err());
    // Adding the second rock later gives the same set and fragments.
    let mut grown = BondSet::build(law(|_| {}), &rocks[..1]).unwrap();
    let mut late = FragmentTracker::new(&grown, &masses[..16]).unwrap();
    grown.add_rocks(&rocks[1..]).unwrap();
    assert!(grown == bonds);
    late.add_new_elements(&grown, &masses).unwrap();
    assert_eq!(late.fragments(&grown), frags);
    assert!(
        grown.add_rocks(&rocks[1..]).is_err(),
        "elements already bonded"
    );
    let short = [BondedRock {
        mesh: &m1,
        first_element: 0,
        frames: &f1[..3],
    }];
    assert!(BondSet::build(law(|_| {}), &short).is_err());
}

/// Checkpoint: a damaged bond set and its fragment tracker survive a JSON round trip, and
/// the restored set continues bit-identically.
#[test]
fn checkpoint_round_trip() {
    let mesh = kuhn_box([2, 2, 2], 0.02, [0.0; 3]);
    let mut sc = scene(&mesh, law(|_| {}));
    let mut s = soa(&sc.states);
    let masses: Vec<f64> = sc.rock.elements.iter().map(|e| e.mass_kg).collect();
    let mut tracker = FragmentTracker::new(&sc.bonds, &masses).unwrap();
    let push = |s: &mut Soa, k: usize| {
        for (e, x) in s.x.iter_mut().enumerate() {
            *x += DVec3::new((e as f64 + k as f64).sin(), 0.0, 0.0) * 2e-5;
        }
    };
    for k in 0..3 {
        push(&mut s, k);
        let r = forces(&mut sc.bonds, &s).2;
        tracker.on_faces_broken(&sc.bonds, &r.broken_faces);
    }
    assert!(sc.bonds.totals().onsets > 0);
    let text = serde_json::to_string(&(&sc.bonds, &tracker)).unwrap();
    let (mut bonds, mut back): (BondSet, FragmentTracker) = serde_json::from_str(&text).unwrap();
    assert!(bonds == sc.bonds && back == tracker);
    push(&mut s, 3);
    let (fa, ta, ra) = forces(&mut sc.bonds, &s);
    let (fb, tb, rb) = forces(&mut bonds, &s);
    assert_eq!((fa, ta, ra), (fb, tb, rb));
    assert_eq!(back.fragments(&bonds), tracker.fragments(&sc.bonds));
}
