// Contact force laws: the WGSL twin of `law.rs` and of the per-contact part of
// `resolve_pair` (`pair.rs`), in f32. Line for line the same arithmetic; see `law.rs` for
// the model (Hertz normal force, restitution-calibrated damping, tangential history
// spring with a Coulomb cap). `law_wgsl_f64()` in `lib.rs` gives the f64 variant.

struct ContactLaw {
    effective_modulus: f32,   // E* (Pa)
    damping_ratio: f32,       // zeta
    friction: f32,            // mu_s
    tangential_ratio: f32,    // kappa = k_t / k_n
    restitution: f32,         // e the damping was calibrated for
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

struct ContactKinematics {
    overlap: f32,               // delta (m)
    r_star: f32,                // R* (m)
    normal: vec3<f32>,          // unit, a -> b
    relative_velocity: vec3<f32>, // of b relative to a at the contact point (m/s)
}

struct ContactForce {
    force: vec3<f32>,           // on b (a gets the opposite), N
    xi: vec3<f32>,              // the new tangential spring, m
}

// (F, k): F = 4/3 E* sqrt(R*) delta^(3/2), k = dF/d delta = 2 E* sqrt(R* delta).
fn hertz_normal(overlap: f32, r_star: f32, e_star: f32) -> vec2<f32> {
    let delta = max(overlap, 0.0);
    let a = sqrt(r_star * delta);
    return vec2<f32>(4.0 / 3.0 * e_star * a * delta, 2.0 * e_star * a);
}

// c_i = 2 zeta sqrt(m*) k_i / sqrt(sum_j k_j).
fn damping_coefficient(damping_ratio: f32, m_eff: f32, k_i: f32, k_pair: f32) -> f32 {
    if (k_pair > 0.0) {
        return 2.0 * damping_ratio * sqrt(m_eff) * k_i / sqrt(k_pair);
    }
    return 0.0;
}

// max(0, F_e - c v_n).
fn normal_force(f_elastic: f32, damping: f32, v_n: f32) -> f32 {
    return max(f_elastic - damping * v_n, 0.0);
}

// The history spring rotated onto the tangent plane (length kept), incremented by
// v_t dt, F_t = -k_t xi - c_t v_t capped by mu F_n (the spring then reset to the cap).
fn tangential_force(
    xi_old: vec3<f32>,
    normal: vec3<f32>,
    v_t: vec3<f32>,
    dt: f32,
    k_t: f32,
    c_t: f32,
    coulomb_limit: f32,
) -> ContactForce {
    let old_len2 = dot(xi_old, xi_old);
    var xi = xi_old - normal * dot(xi_old, normal);
    let proj_len2 = dot(xi, xi);
    if (proj_len2 > 0.0) {
        xi = xi * sqrt(old_len2 / proj_len2);
    }
    xi = xi + v_t * dt;
    var f = -xi * k_t - v_t * c_t;
    let f_len2 = dot(f, f);
    if (f_len2 > coulomb_limit * coulomb_limit) {
        let f_len = sqrt(f_len2);
        if (f_len > 0.0) {
            f = f * (coulomb_limit / f_len);
        } else {
            f = vec3<f32>(0.0);
        }
        if (k_t > 0.0) {
            xi = -f / k_t;
        } else {
            xi = vec3<f32>(0.0);
        }
    }
    return ContactForce(f, xi);
}

// `ContactLaw::force_scaled`: the force on b of one feature contact and its new spring,
// with the pair's constants hoisted (damping per unit stiffness, sqrt(kappa)).
fn contact_force_scaled(
    law: ContactLaw,
    c: ContactKinematics,
    damping_per_stiffness: f32,
    sqrt_kappa: f32,
    xi: vec3<f32>,
    dt: f32,
) -> ContactForce {
    let h = hertz_normal(c.overlap, c.r_star, law.effective_modulus);
    let c_n = damping_per_stiffness * h.y;
    let v_n = dot(c.relative_velocity, c.normal);
    let f_n = normal_force(h.x, c_n, v_n);
    let v_t = c.relative_velocity - c.normal * v_n;
    let k_t = law.tangential_ratio * h.y;
    let c_t = sqrt_kappa * c_n;
    let t = tangential_force(xi, c.normal, v_t, dt, k_t, c_t, law.friction * f_n);
    return ContactForce(c.normal * f_n + t.force, t.xi);
}

// `RigidMotion::velocity_at`: v + omega x (p - x).
fn velocity_at(position: vec3<f32>, velocity: vec3<f32>, omega: vec3<f32>, p: vec3<f32>) -> vec3<f32> {
    return velocity + cross(omega, p - position);
}
