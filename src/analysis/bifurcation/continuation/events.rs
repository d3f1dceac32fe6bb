//! Events along a cycle branch, each located between the two converged points that bracket
//! it: a fold (turning point: the extremum of the parameter along the arclength s, by
//! Brent's minimisation on the points' parameters, see [`turning`]), grazing (a contact's
//! minimum normal force over the period reaches the contact-loss threshold
//! [`IN_CONTACT_THRESHOLD`]) and stick onset (a contact's minimum slip speed reaches zero).
//! Grazing and stick onset are roots in s found by the Illinois variant of regula falsi,
//! each evaluation a corrected branch point; their parameter's error bound is
//! `max |d param / d s| x (bracket width)` plus the point's own error (and the minimum's
//! refinement error over the minimum's slope in the parameter). Also the branch's
//! consistency: a branch whose folds or sides are within its error bounds is unresolved.

use super::{Cont, CycleBranch, CyclePoint, Node};
use crate::analysis::bifurcation::Hopf;
use crate::analysis::IN_CONTACT_THRESHOLD;
use serde::Serialize;
use std::collections::BTreeMap;

/// A located event ends its search when its parameter bound is below this times the
/// parameter scale.
pub const LOCATE_TOL: f64 = 1e-11;
const MAX_LOCATE: usize = 60;

/// A fold (turning point) of a cycle branch: the parameter's extremum along the branch.
#[derive(Clone, Debug, Serialize)]
pub struct Fold {
    pub param: f64,
    /// Bound on the error of `param`.
    pub param_error: f64,
    pub period_s: f64,
    /// The largest contact-force peak to peak there (N/P0).
    pub amplitude: Option<f64>,
    /// Each contact's force peak to peak there (N/P0).
    pub pp: BTreeMap<String, f64>,
    /// Between points `index - 1` and `index` of the branch.
    pub index: usize,
}

/// Grazing or stick onset of one contact along a branch.
#[derive(Clone, Debug, Serialize)]
pub struct Crossing {
    pub param: f64,
    /// Bound on the error of `param`.
    pub param_error: f64,
    pub contact: String,
    pub period_s: f64,
    /// When in the period (from the section) the minimum falls, s.
    pub time_in_period_s: f64,
    /// The minimum there: N/P0 for grazing, m/s for stick onset.
    pub minimum: f64,
    /// The side on which the minimum is below the threshold (contact lost, or sticking):
    /// `increasing` or `decreasing` param.
    pub beyond_for: &'static str,
    /// The largest contact-force peak to peak there (N/P0).
    pub amplitude: Option<f64>,
    /// Between points `index - 1` and `index` of the branch.
    pub index: usize,
}

/// A fold located but not yet confirmed on its far side.
pub(super) struct Pending {
    fold: Fold,
    /// A maximum of the parameter (else a minimum).
    max: bool,
}

/// What a located root gives.
struct Located {
    point: CyclePoint,
    param_error: f64,
    /// The event function's slope in the parameter across the bracket.
    slope: f64,
}

/// The root in s in (0, ds) of `f` along the branch from `a` (value `fa`) to the point at
/// ds (`fb`, tangent `tb`).
fn locate(
    c: &Cont,
    a: &Node,
    pa: &CyclePoint,
    (ds, fb, tb, pb): (f64, f64, f64, f64),
    fa: f64,
    f: &dyn Fn(&Node, &CyclePoint) -> Option<f64>,
) -> Result<Located, String> {
    let n = c.n;
    let slope = (fb - fa) / (pb - pa.param);
    let (mut s0, mut f0, mut t0) = (0.0, fa, a.t[n + 1].abs());
    let (mut s1, mut f1, mut t1) = (ds, fb, tb.abs());
    let mut side = 0;
    let mut best = None;
    for _ in 0..MAX_LOCATE {
        let w = s1 - s0;
        let s = ((s0 * f1 - s1 * f0) / (f1 - f0)).clamp(s0 + 1e-6 * w, s1 - 1e-6 * w);
        let (nd, pt) = c.point_at(a, s)?;
        let v = f(&nd, &pt).ok_or("no period minima at a point of the search")?;
        let tau = nd.t[n + 1].abs();
        if v * f0 > 0.0 {
            (s0, f0, t0) = (s, v, tau);
            if side == -1 {
                f1 *= 0.5;
            }
            side = -1;
        } else {
            (s1, f1, t1) = (s, v, tau);
            if side == 1 {
                f0 *= 0.5;
            }
            side = 1;
        }
        let bound = c.p_s * t0.max(t1) * (s1 - s0);
        best = Some((pt, bound));
        if v == 0.0 || bound < LOCATE_TOL * c.p_s || s1 - s0 < 1e-14 {
            break;
        }
    }
    let (point, bound) = best.ok_or("no search step")?;
    Ok(Located {
        param_error: bound + point.param_error,
        point,
        slope,
    })
}

/// The turning point between `a` (s = 0, `pa`) and the point at `ds` (`pb`): the extremum
/// of the parameter along s (a maximum when `max`), by Brent's minimisation (parabolic
/// steps, golden sections where they fail), each evaluation a corrected branch point. It
/// needs only the points' parameters, not the tangent, whose error shifts the root of
/// d param / d s. The bound is the quadratic model's `|p''| w^2 / 2` over the bracket's
/// wider side w (the curvature from the bracket) plus the errors of the best point and of
/// the bracket's ends (points within their errors of the best may put the extremum just
/// outside the bracket). Where no point inside is beyond an end (the turning within the
/// errors of that end, or the tangent's noise), that end, its bound widened by the points'
/// spread there: [`candidate`] then decides whether it turns.
fn turning(
    c: &Cont,
    a: &Node,
    pa: &CyclePoint,
    ds: f64,
    pb: &CyclePoint,
    max: bool,
) -> Result<Located, String> {
    const GOLD: f64 = 0.381_966_011_250_105_1;
    /// Golden steps towards an end before the interval is given up as no turning.
    const MAX_WALK: usize = 20;
    let sign = if max { -1.0 } else { 1.0 };
    let at = |s: f64| -> Result<((f64, f64, f64), CyclePoint), String> {
        let (_, q) = c.point_at(a, s)?;
        Ok(((s, sign * q.param, q.param_error), q))
    };
    // Bracket (s, g, error), g = +-param, with g(x) below both ends.
    let mut lo = (0.0, sign * pa.param, pa.param_error);
    let mut hi = (ds, sign * pb.param, pb.param_error);
    let (mut x, mut best) = at(GOLD * ds)?;
    // A point not below an end lies past the extremum seen from that end (g falls, then
    // rises): golden steps into that side.
    let mut walk = 0;
    while !(x.1 < lo.1 && x.1 < hi.1) {
        walk += 1;
        if walk > MAX_WALK {
            let (end, p) = if x.1 >= lo.1 { (lo, pa) } else { (hi, pb) };
            return Ok(Located {
                param_error: end.2 + x.2 + (x.1 - end.1).abs(),
                point: p.clone(),
                slope: 0.0,
            });
        }
        let s = if x.1 >= lo.1 {
            hi = x;
            lo.0 + GOLD * (x.0 - lo.0)
        } else {
            lo = x;
            x.0 + (1.0 - GOLD) * (hi.0 - x.0)
        };
        (x, best) = at(s)?;
    }
    let model = |lo: (f64, f64, f64), x: (f64, f64, f64), hi: (f64, f64, f64)| {
        let k = 2.0 * ((hi.1 - x.1) / (hi.0 - x.0) - (x.1 - lo.1) / (x.0 - lo.0)) / (hi.0 - lo.0);
        let w = (x.0 - lo.0).max(hi.0 - x.0);
        0.5 * k.abs() * w * w
    };
    for _ in 0..MAX_LOCATE {
        if model(lo, x, hi) < (LOCATE_TOL * c.p_s).max(x.2) {
            break;
        }
        // The parabola's vertex through the bracket, else a golden section of its wider side.
        let (d1, d2) = (x.0 - lo.0, x.0 - hi.0);
        let (f1, f2) = (x.1 - lo.1, x.1 - hi.1);
        let den = 2.0 * (d1 * f2 - d2 * f1);
        let w = hi.0 - lo.0;
        let mut s = if den != 0.0 { x.0 - (d1 * d1 * f2 - d2 * d2 * f1) / den } else { f64::NAN };
        if !(s > lo.0 + 0.01 * w && s < hi.0 - 0.01 * w) || (s - x.0).abs() < 1e-3 * w {
            s = if x.0 - lo.0 > hi.0 - x.0 { x.0 - GOLD * (x.0 - lo.0) } else { x.0 + GOLD * (hi.0 - x.0) };
        }
        let (u, q) = at(s)?;
        if u.1 < x.1 {
            if s < x.0 {
                hi = x;
            } else {
                lo = x;
            }
            (x, best) = (u, q);
        } else if s < x.0 {
            lo = u;
        } else {
            hi = u;
        }
    }
    Ok(Located {
        param_error: model(lo, x, hi) + x.2 + lo.2.max(hi.2),
        point: best,
        slope: 0.0,
    })
}

fn force_min(p: &CyclePoint, j: usize) -> Option<(f64, f64)> {
    p.minima
        .as_ref()
        .map(|m| (m.force[j].value - IN_CONTACT_THRESHOLD, m.force[j].error))
}

fn slip_min(p: &CyclePoint, j: usize) -> Option<(f64, f64)> {
    p.minima.as_ref().map(|m| (m.slip[j].value, m.slip[j].error))
}

/// Record an unresolved reason (the first one stands).
fn unresolve(br: &mut CycleBranch, why: String) {
    br.unresolved.get_or_insert(why);
}

/// Look for events between the converged points `a` and `b` (at arclength `ds` from `a`).
#[allow(clippy::too_many_arguments)]
pub(super) fn between(
    c: &Cont,
    a: &Node,
    pa: &CyclePoint,
    b: &Node,
    pb: &CyclePoint,
    ds: f64,
    br: &mut CycleBranch,
    pending: &mut Option<Pending>,
) {
    let n = c.n;
    let index = br.points.len();
    confirm(pending, pb, br);
    let (ta, tb) = (a.t[n + 1], b.t[n + 1]);
    if ta * tb < 0.0 {
        if let Some(p) = pending.take() {
            unresolve(
                br,
                format!(
                    "the parameter turns at {} and again before {}, the first turn neither \
                     confirmed nor refuted beyond the error bounds: the continuation does not \
                     resolve the branch there",
                    p.fold.param, pb.param
                ),
            );
        }
        match turning(c, a, pa, ds, pb, ta > 0.0) {
            Ok(l) => {
                let fold = Fold {
                    param: l.point.param,
                    param_error: l.param_error,
                    period_s: l.point.period,
                    amplitude: l.point.amplitude(),
                    pp: l
                        .point
                        .stats
                        .iter()
                        .flat_map(|s| s.contacts.iter().map(|(n, c)| (n.clone(), c.pp)))
                        .collect(),
                    index,
                };
                candidate(fold, pa, pb, br, pending);
            }
            Err(e) => unresolve(
                br,
                format!(
                    "a fold between {} and {} could not be located: {e}",
                    pa.param, pb.param
                ),
            ),
        }
    }
    let names: Vec<String> = c.contact_names();
    for (j, name) in names.iter().enumerate() {
        for grazing in [true, false] {
            let get = if grazing { force_min } else { slip_min };
            let (Some((fa, _)), Some((fb, _))) = (get(pa, j), get(pb, j)) else {
                continue;
            };
            if fa * fb > 0.0 || (fa == 0.0 && fb == 0.0) {
                continue;
            }
            let f = move |_: &Node, p: &CyclePoint| get(p, j).map(|v| v.0);
            match locate(c, a, pa, (ds, fb, tb, pb.param), fa, &f) {
                Ok(l) => {
                    let (m, err) = get(&l.point, j).expect("minima at the located point");
                    let mins = l.point.minima.as_ref().expect("minima");
                    let t = if grazing { mins.force[j].t } else { mins.slip[j].t };
                    let cross = Crossing {
                        param: l.point.param,
                        param_error: l.param_error + err / l.slope.abs(),
                        contact: name.clone(),
                        period_s: l.point.period,
                        time_in_period_s: t,
                        minimum: if grazing { m + IN_CONTACT_THRESHOLD } else { m },
                        beyond_for: if l.slope < 0.0 { "increasing" } else { "decreasing" },
                        amplitude: l.point.amplitude(),
                        index,
                    };
                    if grazing {
                        br.grazing.push(cross);
                    } else {
                        br.stick_onset.push(cross);
                    }
                }
                Err(e) => unresolve(
                    br,
                    format!(
                        "{} of contact `{name}` between {} and {} could not be located: {e}",
                        if grazing { "grazing" } else { "stick onset" },
                        pa.param,
                        pb.param
                    ),
                ),
            }
        }
    }
}

/// A located root of d param / d s between `pa` and `pb` becomes a pending fold when the
/// parameter there lies beyond the bracket (a maximum or a minimum of the parameter) and
/// beyond an earlier point of the same stretch by more than both error bounds; a root that
/// lies between the bracket's parameters (beyond the errors), or has no such earlier point,
/// is the tangent's noise, not a turning (a real turning the points do not show is caught
/// by [`check_consistency`] as a reversal without a fold).
fn candidate(
    fold: Fold,
    pa: &CyclePoint,
    pb: &CyclePoint,
    br: &mut CycleBranch,
    pending: &mut Option<Pending>,
) {
    let (da, db) = (fold.param - pa.param, fold.param - pb.param);
    let (ea, eb) = (pa.param_error + fold.param_error, pb.param_error + fold.param_error);
    if da * db < 0.0 && da.abs() > ea && db.abs() > eb {
        return;
    }
    let max = if da.abs() > db.abs() { da > 0.0 } else { db > 0.0 };
    let from = br.folds.last().map_or(0, |f| f.index);
    let beyond = |q: &CyclePoint| {
        let d = if max { fold.param - q.param } else { q.param - fold.param };
        d - q.param_error - fold.param_error
    };
    if br.points[from..].iter().all(|q| beyond(q) <= 0.0) {
        return;
    }
    *pending = Some(Pending { fold, max });
    confirm(pending, pb, br);
}

/// A pending fold is confirmed by a later point beyond both error bounds on the turned side,
/// and dropped (the tangent's noise) by one beyond them on the other side.
fn confirm(pending: &mut Option<Pending>, q: &CyclePoint, br: &mut CycleBranch) {
    let Some(p) = pending else { return };
    let d = if p.max {
        p.fold.param - q.param
    } else {
        q.param - p.fold.param
    };
    let e = q.param_error + p.fold.param_error;
    if d > e {
        br.folds.push(pending.take().expect("pending").fold);
    } else if d < -e {
        *pending = None;
    }
}

/// At the branch's end, a fold not confirmed on its far side is unresolved.
pub(super) fn close_pending(pending: &mut Option<Pending>, br: &mut CycleBranch) {
    if let Some(p) = pending.take() {
        unresolve(
            br,
            format!(
                "the branch ends just past a turning of the parameter at {} that it does not \
                 resolve",
                p.fold.param
            ),
        );
    }
}

/// When the branch ends because the pad reaches the disc speed (a Coulomb contact would
/// stick), locate the stick onset between the last point and the failing step by
/// bisection on whether the point exists; the reason for the branch's end, if so.
pub(super) fn stick_at_end(
    c: &Cont,
    a: &Node,
    pa: &CyclePoint,
    br: &mut CycleBranch,
    why: &str,
    s_fail: f64,
) -> Option<String> {
    if !why.contains("disc speed") {
        return None;
    }
    let n = c.n;
    let names = c.contact_names();
    let mins = pa.minima.as_ref()?;
    let j = (0..names.len()).min_by(|&x, &y| mins.slip[x].value.total_cmp(&mins.slip[y].value))?;
    let (mut ok, mut bad) = (0.0, s_fail);
    let mut last = pa.clone();
    for _ in 0..MAX_LOCATE {
        let s = 0.5 * (ok + bad);
        match c.point_at(a, s) {
            Ok((_, p)) if p.minima.is_some() => {
                ok = s;
                last = p;
            }
            _ => bad = s,
        }
        if c.p_s * a.t[n + 1].abs().max(1e-3) * (bad - ok) < LOCATE_TOL * c.p_s {
            break;
        }
    }
    let m = last.minima.as_ref()?.slip[j];
    let scale = c.disc_speed().abs();
    // The bracket ends at the first point that would stick: the onset if the minimum there
    // is within the driver's stick tolerance of zero, else something else stopped it.
    if m.value > 1e-3 * scale {
        return None;
    }
    let dp = last.param - pa.param;
    let slope = if dp != 0.0 {
        (m.value - mins.slip[j].value) / dp
    } else {
        f64::NAN
    };
    let err = c.p_s * (bad - ok) * 2.0 * a.t[n + 1].abs().max(1e-3)
        + last.param_error
        + if slope.is_finite() && slope != 0.0 {
            (m.value.abs() + m.error) / slope.abs()
        } else {
            0.0
        };
    br.stick_onset.push(Crossing {
        param: last.param,
        param_error: err,
        contact: names[j].clone(),
        period_s: last.period,
        time_in_period_s: m.t,
        minimum: m.value,
        beyond_for: if dp > 0.0 { "increasing" } else { "decreasing" },
        amplitude: last.amplitude(),
        index: br.points.len(),
    });
    let at = last.param;
    br.points.push(last);
    Some(format!(
        "stick onset of contact `{}` at param = {at}: past it the contact would stick, and \
         the friction law cannot hold the pad at zero slip (the run says: {why})",
        names[j]
    ))
}

/// Fewer converged cycles than this, where the continuation failed, leave a branch unresolved.
const MIN_POINTS: usize = 3;

/// A branch is unresolved when it has no point (or fewer than [`MIN_POINTS`] before the
/// continuation failed), when, before its first fold, resolved
/// points lie on both sides of the Hopf point (its uncertainty taken as its tolerance plus
/// its distance from the normal form's extrapolation), or when its parameter reverses
/// (beyond the error bounds of consecutive points) where no fold was located: each located
/// fold accounts for one reversal.
pub(super) fn check_consistency(br: &mut CycleBranch, h: &Hopf) {
    if br.points.is_empty() {
        let why = format!("no cycle near the Hopf point converged: {}", br.end);
        unresolve(br, why);
        return;
    }
    // A branch whose continuation failed after one or two cycles (not at a located event,
    // not by leaving the grid) shows no direction to read a criticality from.
    if br.points.len() < MIN_POINTS
        && br.stick_onset.is_empty()
        && br.grazing.is_empty()
        && !br.end.starts_with("left the parameter range")
    {
        let why = format!(
            "only {} cycle(s) converged before the continuation stopped ({}): too few to \
             read the branch's direction or criticality",
            br.points.len(),
            br.end
        );
        unresolve(br, why);
        return;
    }
    let spread = br.normal_form().map_or(0.0, |(p0, _, r)| (p0 - h.param).abs() + r);
    let tol = h.param_tolerance + spread;
    let end = br.folds.first().map_or(br.points.len(), |f| f.index);
    let sides: Vec<(f64, bool)> = br.points[..end.min(br.points.len())]
        .iter()
        .filter(|p| (p.param - h.param).abs() > p.param_error + tol)
        .map(|p| (p.param, p.param > h.param))
        .collect();
    if let Some(&(p0, up)) = sides.first() {
        if let Some(&(p1, _)) = sides.iter().find(|s| s.1 != up) {
            unresolve(
                br,
                format!(
                    "cycles on both sides of the Hopf point {} before any fold ({p0} and {p1}, \
                     beyond their error bounds)",
                    h.param
                ),
            );
        }
    }
    // (index of the move's end point, its direction) of the last resolved move; a move is
    // measured from that end point (the anchor), so small steps within their errors that
    // add up to a reversal beyond them are caught too.
    let mut last: Option<(usize, bool)> = None;
    let mut anchor = 0;
    let mut used = vec![false; br.folds.len()];
    for k in 1..br.points.len() {
        let (p, q) = (&br.points[anchor], &br.points[k]);
        let d = q.param - p.param;
        if d.abs() <= p.param_error + q.param_error {
            continue;
        }
        if let Some((i, up)) = last {
            if up != (d > 0.0) {
                let fold = (0..br.folds.len())
                    .find(|&f| !used[f] && br.folds[f].index >= i && br.folds[f].index <= k);
                match fold {
                    Some(f) => used[f] = true,
                    None => {
                        let why = format!(
                            "the parameter reverses between {} and {} where no fold is located: \
                             the continuation does not follow the branch consistently",
                            p.param, q.param
                        );
                        unresolve(br, why);
                        return;
                    }
                }
            }
        }
        last = Some((k, d > 0.0));
        anchor = k;
    }
    if last.is_none() && br.points.len() > 1 {
        let (a, b) = (&br.points[0], &br.points[br.points.len() - 1]);
        let why = format!(
            "no two of its {} cycles differ in the parameter beyond their error bounds \
             ({} +- {:.1e} to {} +- {:.1e}): the branch's direction is not resolved",
            br.points.len(),
            a.param,
            a.param_error,
            b.param,
            b.param_error
        );
        unresolve(br, why);
    }
}
