// Node-spring bond law: the WGSL twin of `node_spring_response` in `law.rs`, in f32.
// Line for line the same arithmetic; see `law.rs` for the model and its invariants.

struct SpringLaw {
    k_n: f32,               // Pa/m
    k_s: f32,               // Pa/m
    normal_strength: f32,   // Pa
    cohesion: f32,          // Pa
    internal_friction: f32,
    g_ic: f32,              // J/m^2
    g_iic: f32,             // J/m^2
    bk_eta: f32,
    damping_beta: f32,      // s
    d_break: f32,
    min_softening_ratio: f32,
    closed_cracks: f32,     // 1: broken springs push while closed (law.rs), 0: they do not
}

struct SpringState {
    phase: u32,
    damage: f32,
    delta_0: f32,           // m
    delta_f: f32,           // m
    delta_max: f32,         // m
    traction_0: f32,        // Pa
    g_c: f32,               // J/m^2
    onset: u32,             // ONSET_*
}

struct SpringResponse {
    t_s: vec3<f32>,         // Pa
    t_n: f32,               // Pa
    energy: f32,            // J/m^2
    event: u32,
    onset: u32,             // ONSET_* met in this evaluation
}

const PHASE_INTACT: u32 = 0u;
const PHASE_SOFTENING: u32 = 1u;
const PHASE_BROKEN: u32 = 2u;

const EVENT_NONE: u32 = 0u;
const EVENT_ONSET: u32 = 1u;
const EVENT_BROKEN: u32 = 3u;

const ONSET_NONE: u32 = 0u;
const ONSET_TENSION: u32 = 1u;
const ONSET_SHEAR: u32 = 2u;
const ONSET_ENERGY_CAP: u32 = 3u;

fn bilinear_damage(delta_0: f32, delta_f: f32, delta_max: f32) -> f32 {
    if (delta_max >= delta_f) {
        return 1.0;
    }
    if (delta_max <= delta_0) {
        return 0.0;
    }
    return clamp(delta_f * (delta_max - delta_0) / (delta_max * (delta_f - delta_0)), 0.0, 1.0);
}

fn bk_toughness(law: SpringLaw, shear_fraction: f32) -> f32 {
    let m = clamp(shear_fraction, 0.0, 1.0);
    if (m <= 0.0) {
        return law.g_ic;
    }
    return law.g_ic + (law.g_iic - law.g_ic) * pow(m, law.bk_eta);
}

fn onset_reached(law: SpringLaw, t_n: f32, t_s_mag: f32) -> bool {
    return t_n >= law.normal_strength || t_s_mag >= law.cohesion - law.internal_friction * t_n;
}

fn energy_cap_reached(law: SpringLaw, twice_w_n: f32, twice_w_s: f32) -> bool {
    let twice_w = twice_w_n + twice_w_s;
    let w_rho = 0.5 * twice_w * law.min_softening_ratio;
    return w_rho >= min(law.g_ic, law.g_iic)
        && twice_w > 0.0
        && w_rho >= bk_toughness(law, twice_w_s / twice_w);
}

// A broken spring (law.rs `broken_response`): no tension, no shear; closed, it pushes
// as the intact spring does, undamped.
fn broken_response(law: SpringLaw, u_n: f32, event: u32, onset: u32) -> SpringResponse {
    var closed = min(u_n, 0.0);
    if (law.closed_cracks == 0.0) {
        closed = 0.0;
    }
    let t_n = law.k_n * closed;
    return SpringResponse(vec3<f32>(0.0), t_n, 0.5 * t_n * closed, event, onset);
}

fn node_spring_response(
    law: SpringLaw,
    state: ptr<function, SpringState>,
    u_n: f32,
    u_s: vec3<f32>,
    v_n: f32,
    v_s: vec3<f32>,
) -> SpringResponse {
    if ((*state).phase == PHASE_BROKEN) {
        return broken_response(law, u_n, EVENT_NONE, ONSET_NONE);
    }
    let k_n = law.k_n;
    let k_s = law.k_s;
    let open = max(u_n, 0.0);
    let us2 = dot(u_s, u_s);
    let delta = sqrt(open * open + us2);
    var event = EVENT_NONE;
    var onset_now = ONSET_NONE;
    if ((*state).phase == PHASE_INTACT) {
        let t_n = k_n * u_n;
        let w_n = k_n * open * open;
        let w_s = k_s * us2;
        let t_s_mag = k_s * sqrt(us2);
        let t_coh = max(t_s_mag - law.internal_friction * max(-t_n, 0.0), 0.0);
        let capped = energy_cap_reached(law, w_n, t_coh * t_coh / k_s);
        let onset = delta > 0.0 && (capped || onset_reached(law, t_n, t_s_mag));
        if (!onset) {
            let beta = law.damping_beta;
            return SpringResponse(
                u_s * k_s + v_s * (beta * k_s),
                t_n + beta * k_n * v_n,
                0.5 * (k_n * u_n * u_n + k_s * us2),
                EVENT_NONE,
                ONSET_NONE,
            );
        }
        let w_t = w_n + w_s;
        let t_0 = w_t / delta;
        let g_c = bk_toughness(law, w_s / w_t);
        let delta_f = max(2.0 * g_c / t_0, law.min_softening_ratio * delta);
        (*state).delta_0 = delta;
        (*state).delta_f = delta_f;
        (*state).delta_max = delta;
        (*state).traction_0 = t_0;
        (*state).g_c = g_c;
        if (capped) {
            (*state).onset = ONSET_ENERGY_CAP;
        } else if (t_n >= law.normal_strength) {
            (*state).onset = ONSET_TENSION;
        } else {
            (*state).onset = ONSET_SHEAR;
        }
        onset_now = (*state).onset;
        (*state).phase = PHASE_SOFTENING;
        event = EVENT_ONSET;
    }
    if (delta > (*state).delta_max) {
        (*state).delta_max = delta;
    }
    let d = bilinear_damage((*state).delta_0, (*state).delta_f, (*state).delta_max);
    if (d > (*state).damage) {
        (*state).damage = d;
    }
    if ((*state).damage >= law.d_break) {
        (*state).phase = PHASE_BROKEN;
        return broken_response(law, u_n, EVENT_BROKEN, onset_now);
    }
    let keep = 1.0 - (*state).damage;
    var t_n = keep * k_n * u_n;
    if (u_n < 0.0) {
        t_n = k_n * u_n;
    }
    let t_s = u_s * (keep * k_s);
    return SpringResponse(t_s, t_n, 0.5 * (t_n * u_n + dot(t_s, u_s)), event, onset_now);
}
