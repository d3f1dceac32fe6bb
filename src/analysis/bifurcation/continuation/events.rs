//! Events along a cycle branch, each located as a solution between the two converged points
//! that bracket it: a fold (the tangent's parameter component d param / d s = 0), grazing
//! (a contact's minimum normal force over the period reaches the contact-loss threshold
//! [`IN_CONTACT_THRESHOLD`]) and stick onset (a contact's minimum slip speed reaches zero).
//! The root in the arclength s is found by the Illinois variant of regula falsi, each
//! evaluation a corrected branch point; the parameter's error bound is
//! `max |d param / d s| x (bracket width)` plus the point's own error (and, for the minima,
//! the minimum's refinement error over the minimum's slope in the parameter). Also the
//! branch's consistency: a branch whose folds or sides are within its error bounds is
//! unresolved.

use super::{Cont, CycleBranch, CyclePoint, Node};
use crate::analysis::bifurcation::Hopf;
use crate::analysis::IN_CONTACT_THRESHOLD;
use serde::Serialize;
use std::collections::BTreeMap;

/// A located event ends its search when its parameter bound is below this times the
/// parameter scale.
pub const LOCATE_TOL: f64 = 1e-11;
const MAX_LOCATE: usize = 60;

/// A fold (turning point) of a cycle branch, located where d param / d s = 0.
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
        let tau = |nd: &Node, _: &CyclePoint| Some(nd.t[n + 1]);
        match locate(c, a, pa, (ds, tb, tb, pb.param), ta, &tau) {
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
    // (index of the move's end point, its direction) of the last resolved move.
    let mut last: Option<(usize, bool)> = None;
    let mut used = vec![false; br.folds.len()];
    for k in 1..br.points.len() {
        let (p, q) = (&br.points[k - 1], &br.points[k]);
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
    }
}
