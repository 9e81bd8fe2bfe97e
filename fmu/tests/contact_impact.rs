//! Net-target contact through the implicit generalized-alpha solver: a ball dropped on a stiff,
//! supported plate (restitution of each damping law, Hertz peak force and duration), a box
//! sliding on a fixed plate (deceleration μ g), a target striking a free-floating membrane and
//! Kevlar net (momentum conservation), and a sphere spinning in a free net (spin lost to
//! friction, total angular momentum kept).

use nalgebra::{Matrix3, Vector3};
use netpocket::ancf::constraints::NodeCoordinates;
use netpocket::ancf::dynamics::{DynamicSolver, GeneralizedAlpha};
use netpocket::ancf::material::{IsotropicPlate, NetPlate, PlateMaterial};
use netpocket::ancf::mesh::Mesh;
use netpocket::ancf::net::NetSystem;
use netpocket::ancf::newton::NewtonOptions;
use netpocket::ancf::system::ImplicitSystem;
use netpocket::contact::coupling::{step_coupled, ContactParameters, NetTargetSystem};
use netpocket::contact::friction::Friction;
use netpocket::contact::law::{hertz_impact, DampingLaw, NormalLaw};
use netpocket::contact::shape::TargetShape;
use netpocket::rigid_body::{RigidBody, RigidBodyState};
use std::sync::Arc;

/// Outcome of one drop.
struct Drop {
    rebound_ratio: f64,
    peak_force: f64,
    duration: f64,
}

/// A 1 kg ball of radius 0.1 m hits, at `speed`, a 1 m × 1 m steel plate 5 cm thick clamped on
/// its four edges, exactly above one contact point (no gravity: the impact speed is `speed`).
fn drop_ball(law: NormalLaw, speed: f64, steps_per_contact: f64) -> Drop {
    let mesh = Mesh::rectangular_plate(1.0, 1.0, 2, 2).unwrap();
    let plate = Arc::new(IsotropicPlate::new(200e9, 0.3, 0.05, 7800.0).unwrap());
    let mut net = NetSystem::new(mesh, plate);
    for edge in ["edge_x0", "edge_x1", "edge_y0", "edge_y1"] {
        net.fix_node_set(edge, NodeCoordinates::All).unwrap();
    }
    let (radius, mass) = (0.1, 1.0);
    let ball = RigidBody::with_principal_inertia(mass, [0.4 * mass * radius * radius; 3]).unwrap();
    // Contact point (i, j) = (3, 3) of element 0 (4 × 4 per element of 0.5 m) is at (0.4375, 0.4375).
    let gap = 2e-4;
    let mut state = RigidBodyState::at_rest(Vector3::new(0.4375, 0.4375, radius + gap));
    state.velocity = Vector3::new(0.0, 0.0, -speed);
    let parameters = ContactParameters {
        law,
        friction: Friction {
            coefficient: 0.0,
            ..Friction::default()
        },
        ..ContactParameters::default()
    };
    let shape = TargetShape::sphere(radius).unwrap();
    let sys = NetTargetSystem::new(net, ball, shape, state, parameters).unwrap();
    let n = sys.dof_count();
    let mut v = vec![0.0; n];
    v[n - 4] = -speed;
    let (_, _, t_c) = hertz_impact(law.stiffness, mass, speed);
    let h = t_c / steps_per_contact;
    let opts = NewtonOptions {
        residual_tolerance: 1e-9,
        ..NewtonOptions::default()
    };
    let mut solver = DynamicSolver::with_velocity(
        sys,
        0.0,
        h,
        GeneralizedAlpha::new(1.0).unwrap(),
        opts,
        Some(&v),
    )
    .unwrap();
    let (mut peak, mut active_steps, mut started) = (0.0_f64, 0usize, false);
    for _ in 0..(3.0 * steps_per_contact) as usize {
        solver.step().unwrap();
        let rep = solver.system().checked_report().unwrap();
        if rep.active_points > 0 {
            assert_eq!(rep.active_points, 1, "the ball should touch one point");
            started = true;
            active_steps += 1;
            peak = peak.max(rep.force_on_target.norm());
        } else if started {
            break;
        }
    }
    assert!(started);
    let vz = solver.velocity()[n - 4];
    Drop {
        rebound_ratio: vz / speed,
        peak_force: peak,
        duration: active_steps as f64 * h,
    }
}

#[test]
fn ball_on_stiff_plate_matches_hertz_peak_force_and_duration() {
    let law = NormalLaw {
        restitution: 1.0,
        ..NormalLaw::default()
    };
    let speed = 1.0;
    let (_, f_max, t_c) = hertz_impact(law.stiffness, 1.0, speed);
    let d = drop_ball(law, speed, 200.0);
    eprintln!(
        "elastic drop: rebound {:.4}, F_max {:.1} N (Hertz {:.1}), duration {:.3} ms (Hertz {:.3})",
        d.rebound_ratio,
        d.peak_force,
        f_max,
        d.duration * 1e3,
        t_c * 1e3
    );
    assert!((d.peak_force / f_max - 1.0).abs() < 0.05);
    assert!((d.duration / t_c - 1.0).abs() < 0.05);
    assert!((d.rebound_ratio - 1.0).abs() < 0.05);
}

#[test]
fn ball_on_stiff_plate_rebounds_with_the_set_restitution() {
    for (damping, e) in [
        (DampingLaw::HuntCrossley, 0.9),
        (DampingLaw::LankaraniNikravesh, 0.9),
        (DampingLaw::Flores, 0.7),
        (DampingLaw::Gonthier, 0.5),
    ] {
        let law = NormalLaw {
            restitution: e,
            damping,
            ..NormalLaw::default()
        };
        let d = drop_ball(law, 1.0, 100.0);
        eprintln!("{damping:?}: e set {e}, measured {:.4}", d.rebound_ratio);
        assert!(
            (d.rebound_ratio / e - 1.0).abs() < 0.05,
            "{damping:?}: {} vs {e}",
            d.rebound_ratio
        );
    }
}

/// What a strike on a free net did.
struct Strike {
    max_points: usize,
    max_force: f64,
    p0: f64,
    l0: f64,
    /// Largest drift of total linear momentum (N s).
    dp: f64,
    /// Largest drift of total angular momentum about the origin (N m s).
    dl: f64,
    iterations_per_step: f64,
    factorizations_per_step: f64,
}

/// A free 4 m × 4 m net (4 × 4 elements, no supports, no loads) of `material`, struck
/// off-centre and obliquely at `speed` (m/s, plus 0.1 and -0.05 m/s sideways) by a 20 kg
/// sphere of radius 0.8 m spinning at (0.3, -0.2, 0.5) rad/s (body), with friction; `steps`
/// steps of 1 ms, rho_inf = 0.8. Momenta are measured about the inertial origin.
fn strike_free_net(
    material: Arc<dyn PlateMaterial>,
    speed: f64,
    steps: usize,
    full_newton: bool,
) -> Strike {
    let mesh = Mesh::rectangular_plate(4.0, 4.0, 4, 4).unwrap();
    let net = NetSystem::new(mesh, material);
    let target = RigidBody::new(
        20.0,
        Matrix3::new(5.2, 0.1, 0.0, 0.1, 5.0, 0.2, 0.0, 0.2, 4.9),
    )
    .unwrap();
    let mut state = RigidBodyState::at_rest(Vector3::new(1.7, 2.2, 0.8 + 0.01));
    state.velocity = Vector3::new(0.1, -0.05, -speed);
    state.body_rates = Vector3::new(0.3, -0.2, 0.5);
    let sys = NetTargetSystem::new(
        net,
        target,
        TargetShape::sphere(0.8).unwrap(),
        state,
        ContactParameters::default(),
    )
    .unwrap();
    let n = sys.dof_count();
    let mut v = vec![0.0; n];
    v[n - 6..n - 3].copy_from_slice(state.velocity.as_slice());
    v[n - 3..].copy_from_slice(state.body_rates.as_slice());
    let opts = NewtonOptions {
        residual_tolerance: 1e-9,
        full_newton,
        ..NewtonOptions::default()
    };
    let mut solver = DynamicSolver::with_velocity(
        sys,
        0.0,
        1e-3,
        GeneralizedAlpha::new(0.8).unwrap(),
        opts,
        Some(&v),
    )
    .unwrap();
    let momenta = |s: &DynamicSolver<NetTargetSystem>| {
        let sys = s.system();
        let vel = s.velocity();
        let mut ts = *sys.target_state();
        ts.velocity = Vector3::new(vel[n - 6], vel[n - 5], vel[n - 4]);
        ts.body_rates = Vector3::new(vel[n - 3], vel[n - 2], vel[n - 1]);
        let p = Vector3::from(sys.net().linear_momentum(&vel[..n - 6]))
            + sys.target().linear_momentum(&ts);
        let l = Vector3::from(sys.net().angular_momentum(&vel[..n - 6]))
            + sys.target().angular_momentum(&ts);
        (p, l)
    };
    let (p0, l0) = momenta(&solver);
    let (mut max_points, mut max_force, mut dp, mut dl) = (0, 0.0_f64, 0.0_f64, 0.0_f64);
    for _ in 0..steps {
        solver.step().unwrap();
        let rep = solver.system().checked_report().unwrap();
        max_points = max_points.max(rep.active_points);
        max_force = max_force.max(rep.force_on_target.norm());
        let (p, l) = momenta(&solver);
        dp = dp.max((p - p0).norm());
        dl = dl.max((l - l0).norm());
    }
    let st = solver.stats();
    Strike {
        max_points,
        max_force,
        p0: p0.norm(),
        l0: l0.norm(),
        dp,
        dl,
        iterations_per_step: st.iterations as f64 / st.steps as f64,
        factorizations_per_step: st.factorizations as f64 / st.steps as f64,
    }
}

impl Strike {
    fn print(&self, what: &str) {
        eprintln!(
            "{what}: up to {} points, {:.2} N; |P0| {:.3}, max |ΔP| {:.2e}; |L0| {:.3}, max |ΔL| {:.2e}; \
             {:.1} Newton iterations and {:.1} factorisations per step",
            self.max_points,
            self.max_force,
            self.p0,
            self.dp,
            self.l0,
            self.dl,
            self.iterations_per_step,
            self.factorizations_per_step
        );
    }
}

#[test]
fn target_striking_a_free_membrane_conserves_momentum() {
    // An isotropic membrane, 2 kg/m², 2e5 N/m.
    let s = strike_free_net(
        Arc::new(IsotropicPlate::new(1e8, 0.3, 2e-3, 1000.0).unwrap()),
        0.5,
        300,
        false,
    );
    s.print("free membrane");
    assert!(
        s.max_points >= 1 && s.max_force > 100.0,
        "the impact did happen"
    );
    assert!(s.dp < 1e-8 * s.p0, "linear momentum drift {:e}", s.dp);
    assert!(s.dl < 1e-6 * s.l0, "angular momentum drift {:e}", s.dl);
}

#[test]
fn target_striking_a_free_kevlar_net_conserves_momentum() {
    // The real net: tension-only Kevlar 49 threads, 0.045 kg/m², 1.95e6 N/m per direction
    // (NetPlate::kevlar_default), struck at 1 m/s. Full Newton: with the slack switch many Gauss
    // points cross the smoothing band (1e-4 strain) in every step, and the modified-Newton reuse
    // policy costs more than it saves (measured over these 200 steps: 26.9 iterations and 15.4
    // factorisations per step against 7.9 and 8.2 with full Newton; 3.4 with linear threads).
    //
    // Linear momentum is conserved to roundoff (forces in equal and opposite pairs). Angular
    // momentum is not conserved exactly by generalized-alpha at rho_inf 0.8: its error is
    // O(h^2) per step and follows the trajectory's high-frequency content. Measured on this
    // strike: 2.7e-7 |L0| with the former quadratic tension ramp, 1.0e-5 |L0| with the C2
    // smoothstep ramp (1b52403; the contact starts 10 ms earlier and the trajectories part).
    // A contact torque missing its lever arm would leave about |F| r t = 60 N x 0.8 m x 0.1 s
    // = 5 N m s, 1e-1 |L0|, so 3e-5 |L0| still tells the two apart by three orders.
    let s = strike_free_net(Arc::new(NetPlate::kevlar_default()), 1.0, 200, true);
    s.print("free Kevlar net");
    assert!(
        s.max_points >= 1 && s.max_force > 1.0,
        "the impact did happen"
    );
    assert!(s.dp < 1e-8 * s.p0, "linear momentum drift {:e}", s.dp);
    assert!(s.dl < 3e-5 * s.l0, "angular momentum drift {:e}", s.dl);
}

#[test]
fn box_sliding_on_a_fixed_plate_decelerates_at_mu_g() {
    // A 10 kg box, 0.5 m × 0.5 m × 0.2 m, under g = 9.81 m/s² along -z, rests on a flat plate
    // whose nodes are all fixed (2 m × 1 m, 4 × 2 elements, 4 × 4 contact points per element:
    // 16 points under the box), starting at its static penetration and sliding along x at
    // 1 m/s. Coulomb: while |v_t| >> v_s the friction is μ times the normal force, the normal
    // forces carry the weight, so the box decelerates at μ g until it stops after v²/(2 μ g).
    let (mu, g, mass, speed) = (0.25, 9.81, 10.0, 1.0);
    let mesh = Mesh::rectangular_plate(2.0, 1.0, 4, 2).unwrap();
    let nodes = mesh.node_count();
    let mut net = NetSystem::new(
        mesh,
        Arc::new(IsotropicPlate::new(200e9, 0.3, 0.02, 7800.0).unwrap()),
    );
    for node in 0..nodes {
        net.fix_node(node, NodeCoordinates::All).unwrap();
    }
    let half = Vector3::new(0.25, 0.25, 0.1);
    let target = RigidBody::with_principal_inertia(
        mass,
        [
            mass * (half.y * half.y + half.z * half.z) / 3.0,
            mass * (half.x * half.x + half.z * half.z) / 3.0,
            mass * (half.x * half.x + half.y * half.y) / 3.0,
        ],
    )
    .unwrap();
    let parameters = ContactParameters {
        friction: Friction {
            coefficient: mu,
            ..Friction::default()
        },
        ..ContactParameters::default()
    };
    // Static penetration: 16 points share the weight, m g / 16 = K δ^1.5.
    let delta0 = (mass * g / 16.0 / parameters.law.stiffness).powf(2.0 / 3.0);
    let mut state = RigidBodyState::at_rest(Vector3::new(0.5, 0.5, half.z - delta0));
    state.velocity = Vector3::new(speed, 0.0, 0.0);
    let mut sys = NetTargetSystem::new(
        net,
        target,
        TargetShape::cuboid(half).unwrap(),
        state,
        parameters,
    )
    .unwrap();
    sys.set_target_load(Vector3::new(0.0, 0.0, -mass * g), Vector3::zeros());
    let n = sys.dof_count();
    let mut v = vec![0.0; n];
    v[n - 6] = speed;
    let h = 1e-3;
    let mut solver = DynamicSolver::with_velocity(
        sys,
        0.0,
        h,
        GeneralizedAlpha::new(0.8).unwrap(),
        NewtonOptions::default(),
        Some(&v),
    )
    .unwrap();
    let slip = parameters.friction.slip_speed;
    // (t, v_x) in the sliding phase, after a 50 ms settling of the normal contact.
    let (mut samples, mut normal_error, mut points) = (Vec::new(), 0.0_f64, (usize::MAX, 0));
    let mut normal_mean = 0.0;
    let x0 = solver.system().target_state().position.x;
    let mut stop = None;
    for k in 1..=600 {
        let rep = step_coupled(&mut solver).unwrap();
        let normal: f64 = rep
            .points
            .iter()
            .map(|p| -p.force_on_target.dot(&p.normal))
            .sum();
        points = (
            points.0.min(rep.active_points),
            points.1.max(rep.active_points),
        );
        let t = k as f64 * h;
        let vx = solver.velocity()[n - 6];
        if vx > 100.0 * slip && t > 0.05 {
            samples.push((t, vx));
            normal_error = normal_error.max((normal / (mass * g) - 1.0).abs());
            normal_mean += normal / (mass * g);
        }
        if vx.abs() < 0.1 * slip && stop.is_none() {
            stop = Some((t, solver.system().target_state().position.x - x0));
        }
    }
    // Least-squares slope of v_x(t) over the sliding phase.
    let m = samples.len() as f64;
    let (st, sv) = samples
        .iter()
        .fold((0.0, 0.0), |(a, b), (t, v)| (a + t, b + v));
    let (tm, vm) = (st / m, sv / m);
    let (num, den) = samples.iter().fold((0.0, 0.0), |(a, b), (t, v)| {
        (a + (t - tm) * (v - vm), b + (t - tm) * (t - tm))
    });
    let deceleration = -num / den;
    let worst_fit = samples
        .iter()
        .map(|(t, v)| (v - (vm - deceleration * (t - tm))).abs())
        .fold(0.0, f64::max);
    let (t_stop, distance) = stop.expect("the box must stop");
    normal_mean /= m;
    eprintln!(
        "sliding box: deceleration {deceleration:.5} m/s² (μ g = {:.5}), worst deviation from a \
         straight v(t) {worst_fit:.2e} m/s; normal force / m g: mean {normal_mean:.6}, worst \
         {normal_error:.2e} off (a point entering as another leaves); {}..{} points; at rest \
         ({t_stop:.3} s) after {distance:.5} m (v²/2μg = {:.5})",
        mu * g,
        points.0,
        points.1,
        speed * speed / (2.0 * mu * g)
    );
    assert!(samples.len() > 300, "{} sliding samples", samples.len());
    assert!(
        (deceleration / (mu * g) - 1.0).abs() < 0.01,
        "deceleration {deceleration} vs μ g {}",
        mu * g
    );
    assert!(
        (normal_mean - 1.0).abs() < 1e-3,
        "mean normal force / m g {normal_mean}"
    );
    assert!(
        normal_error < 0.05,
        "normal force off m g by {normal_error}"
    );
    assert!(
        worst_fit < 1e-3,
        "v(t) is not a straight line: {worst_fit} m/s off"
    );
    assert!((distance / (speed * speed / (2.0 * mu * g)) - 1.0).abs() < 0.01);
}

/// What the spinning sphere did in the free net.
struct Spin {
    /// Spin rate about x at the start and the end (rad/s, body = inertial axes here).
    omega: (f64, f64),
    /// Total angular momentum of net + sphere about the origin at the start, and its largest
    /// drift (N m s).
    l0: f64,
    dl: f64,
    /// Largest drift of total linear momentum (N s) and its initial size.
    p0: f64,
    dp: f64,
    /// `μ Σ ∫ F_n ρ dt` (N m s): the friction moment's impulse if every point slips along the
    /// sphere's surface velocity, `ρ` a point's distance from the spin axis.
    friction_impulse: f64,
    max_points: usize,
    iterations_per_step: f64,
}

/// A 20 kg sphere of radius 0.8 m spinning at `spin` rad/s about x (parallel to the net) is
/// pressed at 0.3 m/s into the middle of a free 4 m × 4 m Kevlar net (4 × 4 elements) with
/// friction `mu`; `steps` steps of 1 ms.
fn spin_in_free_net(mu: f64, spin: f64, steps: usize) -> Spin {
    let mesh = Mesh::rectangular_plate(4.0, 4.0, 4, 4).unwrap();
    let net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
    let (mass, radius) = (20.0, 0.8);
    let target =
        RigidBody::with_principal_inertia(mass, [0.4 * mass * radius * radius; 3]).unwrap();
    // Centred over the contact point at (1.9375, 1.9375) of element 5.
    let mut state = RigidBodyState::at_rest(Vector3::new(1.9375, 1.9375, radius + 0.005));
    state.velocity = Vector3::new(0.0, 0.0, -0.3);
    state.body_rates = Vector3::new(spin, 0.0, 0.0);
    let parameters = ContactParameters {
        friction: Friction {
            coefficient: mu,
            ..Friction::default()
        },
        ..ContactParameters::default()
    };
    let sys = NetTargetSystem::new(
        net,
        target,
        TargetShape::sphere(radius).unwrap(),
        state,
        parameters,
    )
    .unwrap();
    let n = sys.dof_count();
    let mut v = vec![0.0; n];
    v[n - 6..n - 3].copy_from_slice(state.velocity.as_slice());
    v[n - 3..].copy_from_slice(state.body_rates.as_slice());
    let opts = NewtonOptions {
        residual_tolerance: 1e-9,
        full_newton: true,
        ..NewtonOptions::default()
    };
    let h = 1e-3;
    let mut solver = DynamicSolver::with_velocity(
        sys,
        0.0,
        h,
        GeneralizedAlpha::new(0.8).unwrap(),
        opts,
        Some(&v),
    )
    .unwrap();
    let momenta = |s: &DynamicSolver<NetTargetSystem>| {
        let sys = s.system();
        let vel = s.velocity();
        let mut ts = *sys.target_state();
        ts.velocity = Vector3::new(vel[n - 6], vel[n - 5], vel[n - 4]);
        ts.body_rates = Vector3::new(vel[n - 3], vel[n - 2], vel[n - 1]);
        let p = Vector3::from(sys.net().linear_momentum(&vel[..n - 6]))
            + sys.target().linear_momentum(&ts);
        let l = Vector3::from(sys.net().angular_momentum(&vel[..n - 6]))
            + sys.target().angular_momentum(&ts);
        (p, l)
    };
    let (p0, l0) = momenta(&solver);
    let (mut dp, mut dl, mut impulse, mut max_points) = (0.0_f64, 0.0_f64, 0.0, 0);
    for _ in 0..steps {
        let rep = step_coupled(&mut solver).unwrap().clone();
        let x = solver.system().target_state().position;
        max_points = max_points.max(rep.active_points);
        impulse += h
            * mu
            * rep
                .points
                .iter()
                .map(|p| {
                    let d = p.position - x;
                    -p.force_on_target.dot(&p.normal) * d.y.hypot(d.z)
                })
                .sum::<f64>();
        let (p, l) = momenta(&solver);
        dp = dp.max((p - p0).norm());
        dl = dl.max((l - l0).norm());
    }
    let st = solver.stats();
    let w = solver.system().target_state().orientation * solver.system().target_state().body_rates;
    Spin {
        omega: (spin, w.x),
        l0: l0.norm(),
        dl,
        p0: p0.norm(),
        dp,
        friction_impulse: impulse,
        max_points,
        iterations_per_step: st.iterations as f64 / st.steps as f64,
    }
}

#[test]
fn sphere_spinning_in_a_free_net_loses_spin_to_friction_and_keeps_angular_momentum() {
    let inertia = 0.4 * 20.0 * 0.8 * 0.8;
    for mu in [0.25, 0.0] {
        let s = spin_in_free_net(mu, 5.0, 250);
        let spin_loss = inertia * (s.omega.0 - s.omega.1);
        eprintln!(
            "spinning sphere, μ = {mu}: ω_x {:.4} -> {:.6} rad/s, J Δω {spin_loss:.4e} N m s vs \
             μ Σ∫F_n ρ dt {:.4e}; up to {} points; |L0| {:.3}, max |ΔL| {:.2e}; |P0| {:.3}, \
             max |ΔP| {:.2e}; {:.1} iterations per step",
            s.omega.0,
            s.omega.1,
            s.friction_impulse,
            s.max_points,
            s.l0,
            s.dl,
            s.p0,
            s.dp,
            s.iterations_per_step
        );
        assert!(s.max_points >= 1, "the sphere must touch the net");
        // Generalized-alpha conserves linear momentum exactly and angular momentum to its
        // accuracy (measured 2.8e-8 relative here, with or without friction).
        assert!(s.dp < 1e-12 * s.p0, "linear momentum drift {:e}", s.dp);
        assert!(s.dl < 1e-7 * s.l0, "angular momentum drift {:e}", s.dl);
        if mu > 0.0 {
            // The spin lost is the friction moment's impulse (measured within 0.1 %).
            assert!(spin_loss > 0.0 && s.friction_impulse > 0.0);
            assert!(
                (spin_loss / s.friction_impulse - 1.0).abs() < 0.02,
                "spin loss {spin_loss} vs friction impulse {}",
                s.friction_impulse
            );
        } else {
            // Normal forces on a sphere pass through its centre: no friction, no spin change.
            assert!((s.omega.1 - s.omega.0).abs() < 1e-10 * s.omega.0);
        }
    }
}
