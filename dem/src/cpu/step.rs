//! One velocity-Verlet step on the CPU: half kick, drift and free rotation, walls to the
//! new time, NaN and domain guard, the Verlet check (and rebuild), forces, half kick.

use rayon::prelude::*;

use super::CpuScratch;
use super::broad::{moved_since_rebuild, pose_walls, rebuild};
use super::forces::compute_forces;
use crate::integrate::{angular_velocity, free_rotation, kick};
use crate::world::deactivate;
use crate::{DemError, World};

/// One velocity-Verlet step of `world` (the reference backend's step); `s` must be
/// synced with the world.
///
/// # Errors
/// [`DemError::NonFinite`] when a body's state is no longer finite.
pub(super) fn step(
    world: &mut World,
    s: &mut CpuScratch,
    pool: &rayon::ThreadPool,
) -> Result<(), DemError> {
    let dt = world.config.time_step_s;
    let g = world.config.gravity_m_s2;
    let t_start = std::time::Instant::now();
    {
        let b = &mut world.state.bodies;
        let omega = &mut s.omega;
        pool.install(|| {
            b.position
                .par_iter_mut()
                .zip(b.velocity.par_iter_mut())
                .zip(b.rotation.par_iter_mut())
                .zip(b.angular_momentum_body.par_iter_mut())
                .zip(b.force.par_iter().zip(omega.par_iter_mut()))
                .zip(
                    b.torque.par_iter().zip(
                        b.mass_kg
                            .par_iter()
                            .zip(b.inertia_kg_m2.par_iter().zip(b.active.par_iter())),
                    ),
                )
                .with_min_len(256)
                .for_each(
                    |(((((x, v), q), l), (f, w)), (t, (m, (inertia, active))))| {
                        if *active {
                            kick(v, l, *q, *f, *t, *m, g, 0.5 * dt);
                            *x += *v * dt;
                            free_rotation(q, l, *inertia, dt);
                        }
                        *w = angular_velocity(*q, *l, *inertia);
                    },
                )
        });
    }
    s.cores_stale = true;
    world.state.time_s = world.config.time_step_s * (world.state.step + 1) as f64;
    world.state.step += 1;
    pose_walls(world, &mut s.posed);
    check_bodies(world, s, pool)?;
    let t_broad = std::time::Instant::now();
    let moved = moved_since_rebuild(world, s, pool);
    if world.state.rebuild_pending || moved > 0.5 * world.skin_m {
        rebuild(world, s, Some(pool));
    }
    let t_forces = std::time::Instant::now();
    compute_forces(world, s, Some(pool), true)?;
    if world.config.local_damping > 0.0 {
        local_damping(world, &s.omega, pool);
    }
    let t_kick = std::time::Instant::now();
    {
        let b = &mut world.state.bodies;
        let omega = &mut s.omega;
        pool.install(|| {
            b.velocity
                .par_iter_mut()
                .zip(b.angular_momentum_body.par_iter_mut())
                .zip(b.rotation.par_iter().zip(omega.par_iter_mut()))
                .zip(b.force.par_iter().zip(b.torque.par_iter()))
                .zip(
                    b.mass_kg
                        .par_iter()
                        .zip(b.inertia_kg_m2.par_iter().zip(b.active.par_iter())),
                )
                .with_min_len(256)
                .for_each(|((((v, l), (q, w)), (f, t)), (m, (inertia, active)))| {
                    if *active {
                        kick(v, l, *q, *f, *t, *m, g, 0.5 * dt);
                    }
                    *w = angular_velocity(*q, *l, *inertia);
                })
        });
    }
    s.times.integrate_s += (t_broad - t_start).as_secs_f64() + t_kick.elapsed().as_secs_f64();
    s.times.broad_phase_s += (t_forces - t_broad).as_secs_f64();
    s.times.steps += 1;
    Ok(())
}

/// NaN guard and domain check: a body whose centre left the domain is deactivated
/// (counted in [`crate::Events::left_domain`]).
fn check_bodies(
    world: &mut World,
    s: &mut CpuScratch,
    pool: &rayon::ThreadPool,
) -> Result<(), DemError> {
    let (lo, hi) = (world.config.domain_min_m, world.config.domain_max_m);
    let st = &mut world.state;
    let step = st.step;
    let b = &mut st.bodies;
    // The first body needing attention, found in parallel (usually none).
    let flagged = |i: usize| {
        b.active[i]
            && !(b.position[i].is_finite()
                && b.velocity[i].is_finite()
                && b.angular_momentum_body[i].is_finite()
                && b.rotation[i].is_finite()
                && !b.position[i].cmplt(lo).any()
                && !b.position[i].cmpgt(hi).any())
    };
    let Some(first) = pool.install(|| {
        (0..b.len())
            .into_par_iter()
            .with_min_len(1024)
            .position_first(flagged)
    }) else {
        return Ok(());
    };
    for i in first..b.len() {
        if !b.active[i] {
            continue;
        }
        if !(b.position[i].is_finite()
            && b.velocity[i].is_finite()
            && b.angular_momentum_body[i].is_finite()
            && b.rotation[i].is_finite())
        {
            return Err(DemError::NonFinite { body: i, step });
        }
        let x = b.position[i];
        if x.cmplt(lo).any() || x.cmpgt(hi).any() {
            deactivate(b, i);
            s.omega[i] = glam::DVec3::ZERO;
            st.events.left_domain += 1;
            st.rebuild_pending = true;
        }
    }
    Ok(())
}

/// Cundall's local damping ([`crate::DemConfig::local_damping`]): each component of the
/// net force F + m g and of the torque is reduced by α times its magnitude against the
/// sign of the velocity (angular velocity) component at the force evaluation (the
/// half-step one). The damped force is what both half kicks use (it is stored as the
/// body's force), so the step stays one velocity-Verlet step of a modified force.
fn local_damping(world: &mut World, omega: &[glam::DVec3], pool: &rayon::ThreadPool) {
    let alpha = world.config.local_damping;
    let g = world.config.gravity_m_s2;
    let b = &mut world.state.bodies;
    let damp = |f: glam::DVec3, net: glam::DVec3, v: glam::DVec3| {
        let sign = |x: f64| {
            if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else {
                0.0
            }
        };
        f - alpha
            * glam::DVec3::new(
                net.x.abs() * sign(v.x),
                net.y.abs() * sign(v.y),
                net.z.abs() * sign(v.z),
            )
    };
    pool.install(|| {
        b.force
            .par_iter_mut()
            .zip(b.torque.par_iter_mut())
            .zip(b.velocity.par_iter().zip(omega.par_iter()))
            .zip(b.mass_kg.par_iter().zip(b.active.par_iter()))
            .with_min_len(256)
            .for_each(|(((f, t), (v, w)), (m, active))| {
                if *active {
                    *f = damp(*f, *f + *m * g, *v);
                    *t = damp(*t, *t, *w);
                }
            })
    });
}
