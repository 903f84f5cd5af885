//! The paper's derived parameters (section 3) and its simulation finding
//! (section 4): the reversal lag with Kp = 25, Kd = 0.1 against Kp = 10.08.

use ballbar_sim::{
    Controller, DriveParameters, Friction, MovementCycle, ServoAxis, movement_cycle, step_response,
};

fn within(ours: f64, paper: f64, rel: f64) -> bool {
    ((ours - paper) / paper).abs() <= rel
}

#[test]
fn derived_parameters_match_the_paper() {
    let p = DriveParameters::paper_table_1();
    let d = p.derived();
    assert!(within(d.alpha, 0.3441, 0.005), "α = {}", d.alpha);
    assert!(within(d.k1_rad_per_v_s, 9.8181, 0.005), "K1 = {}", d.k1_rad_per_v_s);
    assert!(within(d.kc_v_per_bit, 9.7656e-4, 1e-4), "Kc = {}", d.kc_v_per_bit);
    let kp = p.kp_for_damping(0.707);
    assert!(within(kp, 10.0821, 0.005), "Kp = {kp}");
    // Eq. (21): ωn = 2ξK, and the loop built with that Kp has ξ = 0.707.
    let cl = p.closed_loop(kp);
    assert!((cl.xi - 0.707).abs() < 1e-12);
    assert!((cl.omega_n_rad_per_s - 2.0 * cl.xi * cl.k_per_s).abs() < 1e-9);
    // Ke, Kg, and the BLU: 2500 pulses per 5 mm → 2 µm.
    assert!((d.ke_pulses_per_rad - 2500.0 / std::f64::consts::TAU).abs() < 1e-12);
    assert!((d.kg_m_per_rad - 0.005 / std::f64::consts::TAU).abs() < 1e-15);
    assert!((d.blu_um - 2.0).abs() < 1e-12);
    // τ = α·τm with τm from the load inertia: 13.04 ms.
    assert!((d.tau_s - 0.013042).abs() < 1e-5, "τ = {}", d.tau_s);
}

#[test]
fn table_1_as_printed_does_not_give_the_derived_values() {
    let p = DriveParameters::paper_table_1_as_printed();
    let d = p.derived();
    // Kth = 0.00668 gives a weak tachometer loop: α = 0.84, not 0.344.
    assert!(within(d.alpha, 0.8398, 0.001), "α = {}", d.alpha);
    // The rotor inertia alone gives Table 1's τm ≈ 4 ms …
    assert!(within(d.tau_m_s, 0.004, 0.01), "τm = {}", d.tau_m_s);
    // … and a Kp far from the paper's.
    assert!(!within(p.kp_for_damping(0.707), 10.0821, 0.05));
}

#[test]
fn eq_13_cannot_give_ka_at_the_rated_speed() {
    // With the tachometer gain that reproduces α, the steady speed at the
    // DAC's full 8 V is bounded by U/Kth however large Ka is: below the
    // rated 2500 1/min, so eq. (13) has no solution for Ka.
    let mut p = DriveParameters::paper_table_1();
    let rated = p.rated_speed_rpm * std::f64::consts::TAU / 60.0;
    p.amplifier_gain = 1e9;
    let w = p.eq13_speed_rad_per_s(8.0, 0.0);
    assert!(
        (w - 8.0 / p.tachometer_gain_v_s_per_rad).abs() < 1e-3 && w < rated,
        "ω = {w}, rated {rated}"
    );
    // With the paper's Ka, 8 V gives K1·8 = 78.6 rad/s.
    let p = DriveParameters::paper_table_1();
    assert!((p.eq13_speed_rad_per_s(8.0, 0.0) - 8.0 * p.derived().k1_rad_per_v_s).abs() < 1e-12);
}

fn axis(kp: f64, kd: f64, friction: Friction) -> ServoAxis {
    ServoAxis { controller: Controller { kp, kd }, friction, ..ServoAxis::paper() }
}

#[test]
fn the_retuned_controller_turns_round_significantly_sooner() {
    let kp0 = DriveParameters::paper_table_1().kp_for_damping(0.707);
    let cycle = MovementCycle::default();
    for friction in [Friction::default(), ballbar_sim::scenario::PAPER_FRICTION_Y] {
        let before = movement_cycle(&axis(kp0, 0.0, friction), &cycle).unwrap();
        let after = movement_cycle(&axis(25.0, 0.1, friction), &cycle).unwrap();
        eprintln!(
            "friction {friction:?}: lag {:.1} ms → {:.1} ms, peak following error {:.0} µm → {:.0} µm",
            before.reversal_lag_ms,
            after.reversal_lag_ms,
            before.peak_following_error_um,
            after.peak_following_error_um
        );
        assert!(after.reversal_lag_ms < 0.6 * before.reversal_lag_ms);
        assert!(after.peak_following_error_um < before.peak_following_error_um);
    }
    // Without friction, the lag is about the loop's velocity lag 1/K plus
    // the controller's hold: 26 ms and 10.5 ms for K = 38.3 and 95.4 1/s.
    let b = movement_cycle(&axis(kp0, 0.0, Friction::default()), &cycle).unwrap();
    assert!((20.0..35.0).contains(&b.reversal_lag_ms), "{}", b.reversal_lag_ms);
}

#[test]
fn kp_25_without_d_oscillates_more_than_with_it() {
    let p_only = step_response(&axis(25.0, 0.0, Friction::default()), 0.1, 1.0, 1e-4).unwrap();
    let pd = step_response(&axis(25.0, 0.1, Friction::default()), 0.1, 1.0, 1e-4).unwrap();
    let kp0 = DriveParameters::paper_table_1().kp_for_damping(0.707);
    let base = step_response(&axis(kp0, 0.0, Friction::default()), 0.1, 1.0, 1e-4).unwrap();
    eprintln!(
        "overshoot: Kp 10.05 {:.1} %, Kp 25 {:.1} % ({} crossings), Kp 25 Kd 0.1 {:.1} % ({} crossings)",
        base.overshoot_percent,
        p_only.overshoot_percent,
        p_only.crossings,
        pd.overshoot_percent,
        pd.crossings
    );
    assert!(p_only.overshoot_percent > pd.overshoot_percent + 10.0);
    assert!(p_only.crossings > 2 * pd.crossings);
    assert!(p_only.settling_time_s > 2.0 * pd.settling_time_s);
    assert!(p_only.overshoot_percent > base.overshoot_percent);
}

#[test]
fn bad_parameters_are_refused() {
    let mut a = ServoAxis::paper();
    a.params.sampling_period_s = 0.0;
    let e = step_response(&a, 0.1, 1.0, 1e-4).unwrap_err();
    assert!(e.to_string().contains("sampling_period_s"), "{e}");
    let mut a = ServoAxis::paper();
    a.controller.kp = f64::NAN;
    assert!(movement_cycle(&a, &MovementCycle::default()).is_err());
}
