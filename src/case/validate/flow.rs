//! `[flow]`: open sides only on a rectangle (regular, or the fitted square's reference), tangential moving walls, a positive
//! inflow, and a way out for every inflow (an incompressible fluid cannot be pushed into a
//! domain whose every other side is a wall).
use super::{finite_pair, issue, positive, Check};
use crate::case::{Case, Domain, Side, SideName};

pub(super) fn check_flow(case: &Case) -> Check {
    let flow = &case.flow;
    let Some((first, _)) = flow.sides().find(|(_, s)| !s.is_wall()) else {
        return Ok(());
    };
    let key = |s: SideName| format!("flow.{}", s.key());
    if !matches!(case.domain, Domain::Rectangle { .. }) {
        return Err(issue(
            key(first),
            "flow conditions other than a wall need a rectangular domain",
            "use `[domain]` with `kind = \"rectangle\"`, or remove `[flow]`",
        ));
    }
    for (name, side) in flow.sides() {
        check_side(name, side, &key(name))?;
    }
    if let (Some(name), false) = (flow.inflows().next(), flow.has_outflow()) {
        return Err(issue(
            format!("{}.kind", key(name)),
            "an inflow needs an outflow side: the fluid is incompressible and every other \
             side is a wall",
            format!(
                "set `flow.{} = {{ kind = \"outflow\" }}` (or another side)",
                name.opposite().key()
            ),
        ));
    }
    Ok(())
}

fn check_side(name: SideName, side: &Side, key: &str) -> Check {
    match *side {
        Side::MovingWall { velocity } => {
            let k = format!("{key}.velocity");
            finite_pair(velocity, &k)?;
            let n = name.normal();
            let normal = velocity[0] * n[0] + velocity[1] * n[1];
            if normal != 0.0 {
                return Err(issue(
                    k,
                    format!(
                        "a moving wall slides along itself; its velocity has the normal \
                         component {normal}"
                    ),
                    "give `velocity` a zero component normal to the side (use an inflow or \
                     outflow for flow through it)",
                ));
            }
            Ok(())
        }
        Side::Inflow { mean, .. } => positive(mean, &format!("{key}.mean"), "the inflow speed"),
        Side::Wall | Side::Outflow => Ok(()),
    }
}
