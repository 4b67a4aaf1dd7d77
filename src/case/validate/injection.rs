//! `[injection]` and `[capture]`: one inflow to feed, a schedule that is a rate or ascending
//! times, a band of centres that keeps the particles off the side walls, and a material.
use super::{check_law, finite, issue, non_negative, positive, Check};
use crate::case::{Case, Domain, SideName};

pub(super) fn check_injection(case: &Case) -> Check {
    if let Some(c) = &case.capture {
        positive(c.hold_time, "capture.hold_time", "the hold time")?;
    }
    let Some(inj) = &case.injection else {
        return Ok(());
    };
    let inflows: Vec<SideName> = case.flow.inflows().collect();
    let Some(&side) = inflows.first().filter(|_| inflows.len() == 1) else {
        return Err(issue(
            "injection",
            format!(
                "particles are injected through the inflow, and the case has {}",
                inflows.len()
            ),
            "give exactly one side `kind = \"inflow\"` under [flow] (and an outflow)",
        ));
    };
    check_schedule(inj.rate, inj.times.as_deref())?;
    positive(inj.radius, "injection.radius", "the radius")?;
    check_law(&inj.particle([0.0; 2]), &|k| format!("injection.{k}"))?;
    let Domain::Rectangle { x, y } = case.domain else {
        unreachable!("an inflow is only accepted on a rectangle (check_flow)");
    };
    check_band(inj.band, inj.radius, [x, y][side.along_axis()])
}

fn check_schedule(rate: Option<f64>, times: Option<&[f64]>) -> Check {
    match (rate, times) {
        (Some(_), Some(_)) => Err(issue(
            "injection.times",
            "`rate` and `times` both set the schedule",
            "keep one of `injection.rate` and `injection.times`",
        )),
        (None, None) => Err(issue(
            "injection.rate",
            "missing field `rate`: the injection needs a schedule",
            "add `rate` (particles per unit time) or `times = [...]`",
        )),
        (Some(r), None) => positive(r, "injection.rate", "the injection rate"),
        (None, Some(t)) => {
            for v in t {
                non_negative(*v, "injection.times", "an injection time")?;
            }
            let ascending = t.windows(2).all(|w| w[0] <= w[1]) && !t.is_empty();
            let fix = "list at least one time, in ascending order";
            let msg = format!("the times must be ascending and not empty, found {t:?}");
            super::require(ascending, "injection.times", msg, fix)
        }
    }
}

/// The band's centres must keep the particle inside the inlet: span[0] + r <= s0 <= s1 <=
/// span[1] - r.
fn check_band(band: [f64; 2], r: f64, span: [f64; 2]) -> Check {
    finite(band[0], "injection.band")?;
    finite(band[1], "injection.band")?;
    if 2.0 * r >= span[1] - span[0] {
        return Err(issue(
            "injection.radius",
            format!(
                "a particle of radius {r} does not fit the inlet, {} wide",
                span[1] - span[0]
            ),
            "use a smaller `injection.radius` or a wider channel",
        ));
    }
    let (lo, hi) = (span[0] + r, span[1] - r);
    let inside = band[0] <= band[1] && band[0] >= lo && band[1] <= hi;
    let msg = format!(
        "the band {band:?} puts centres outside the inlet's [{lo}, {hi}] (the span less a radius at each end)"
    );
    let fix = format!("set `injection.band` within [{lo}, {hi}], lower bound first");
    super::require(inside, "injection.band", msg, &fix)
}
