//! The paper's figures (Li et al. 2024, Section 4: Table 4, the sine and measured-sea text) and
//! the rows of `ahc sim --paper`, ours beside theirs.

use ahc_report::record::Scores;

/// The paper's figures for a case and controller (Section 4: Table 4, the sine and measured-sea text).
#[derive(Clone, Copy, Default)]
pub struct Paper {
    pub zeta: Option<f64>,
    pub delta_max_m: Option<f64>,
    /// A step's rise, peak, overshoot (fraction) and settling, s.
    pub step: Option<(f64, f64, f64, f64)>,
}

pub fn paper(case: &str, controller: &str) -> Paper {
    match (case, controller) {
        ("step", "pid-no-overshoot") => Paper {
            step: Some((1.3445, 2.34, 0.0, 1.7077)),
            ..Default::default()
        },
        ("step", "pid-overshoot") => Paper {
            step: Some((1.3347, 1.89, 0.0118, 1.6563)),
            ..Default::default()
        },
        ("step", "adrc") => Paper {
            step: Some((1.0257, 1.57, 0.0, 1.3532)),
            ..Default::default()
        },
        // The paper reports one PID for the sine and the measured sea; its figures are given against
        // the no-overshoot tuning here.
        ("sine", "pid-no-overshoot") => Paper {
            zeta: Some(0.8346),
            delta_max_m: Some(0.061),
            step: None,
        },
        ("sine", "adrc") => Paper {
            zeta: Some(0.9152),
            delta_max_m: Some(0.045),
            step: None,
        },
        ("sea" | "seapath", "pid-no-overshoot") => Paper {
            zeta: Some(0.7516),
            delta_max_m: Some(0.079),
            step: None,
        },
        ("sea" | "seapath", "adrc") => Paper {
            zeta: Some(0.9081),
            delta_max_m: Some(0.061),
            step: None,
        },
        _ => Paper::default(),
    }
}

pub const CASES: [&str; 4] = ["step", "sine", "sea", "seapath"];
pub const CONTROLLERS: [&str; 3] = ["adrc", "pid-no-overshoot", "pid-overshoot"];

/// What the table's cases are, and why the step's rise differs from the paper's.
pub const NOTES: &str = "sea = JONSWAP (Tp 8 s) rescaled to the paper's 0.374 m maximum; seapath = the measured Seapath record
rescaled likewise (the paper's own measured record is not published). Step: the payout's response to a
1 m step of measured heave. At Table 2's rope-speed limit (0.5 m/s) the 10-90 % rise takes 0.8 m / 0.5 m/s
= 1.6 s; the limit applies to the speed set-point and the measured speed overshoots it by a few per cent,
hence rises slightly under 1.6 s. The paper's 1.03 s would need 0.78 m/s, beyond its own winch.";

/// The table's header line.
pub fn header() -> String {
    line(
        "case",
        "controller",
        ["ζ %", "Δmax m", "rise", "peak", "over%", "settle"].map(String::from),
        ["ζ %", "Δmax", "rise", "peak", "over%", "settle"].map(String::from),
    )
}

/// One case's row: our ζ, Δmax (none for a step: its figures are the response's), rise, peak,
/// overshoot and settling, then the paper's.
pub fn row(case: &str, controller: &str, s: &Scores) -> String {
    let p = paper(case, controller);
    let f = |v: Option<f64>, scale: f64, d: usize| {
        v.map_or("-".to_string(), |v| format!("{:.d$}", v * scale))
    };
    let is_step = s.rise_time_s.is_some();
    let unless_step = |v: String| if is_step { "-".into() } else { v };
    let ours = [
        unless_step(f(s.zeta, 100.0, 2)),
        unless_step(f(s.delta_max_m, 1.0, 4)),
        f(s.rise_time_s, 1.0, 3),
        f(s.peak_time_s, 1.0, 3),
        f(s.overshoot, 100.0, 2),
        f(s.settling_time_s, 1.0, 3),
    ];
    let theirs = [
        f(p.zeta, 100.0, 2),
        f(p.delta_max_m, 1.0, 3),
        f(p.step.map(|x| x.0), 1.0, 3),
        f(p.step.map(|x| x.1), 1.0, 2),
        f(p.step.map(|x| x.2), 100.0, 2),
        f(p.step.map(|x| x.3), 1.0, 3),
    ];
    line(case, controller, ours, theirs)
}

fn line(case: &str, controller: &str, ours: [String; 6], theirs: [String; 6]) -> String {
    let [a, b, c, d, e, f] = &ours;
    let [g, h, i, j, k, l] = &theirs;
    format!(
        "{case:8} {controller:17} | {a:>7} {b:>7} {c:>6} {d:>6} {e:>6} {f:>6} | paper: {g:>6} {h:>6} {i:>6} {j:>5} {k:>5} {l:>6}"
    )
}
