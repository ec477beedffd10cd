//! The units a grid's runs go in: GA, PSO and `milp` of one instance
//! together (`methods::shared`), every other run alone.

use super::{Job, RunRecord, run};
use crate::methods::SolveError;

/// `todo`'s runs grouped into the units that run together, as indices
/// into `todo`, in the order of each unit's first run: GA, PSO and `milp`
/// of one instance form one unit where `milp` takes their plans as its
/// incumbents (`methods::shared`: one GA and one PSO search for the three
/// runs, not two of each); every other run is a unit of its own.
pub fn units(todo: &[&Job]) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut taken = vec![false; todo.len()];
    for i in 0..todo.len() {
        if taken[i] {
            continue;
        }
        let j = todo[i];
        let shared = shared_unit(todo, j);
        match shared {
            Some(unit) if unit.contains(&i) && unit.iter().all(|&k| !taken[k]) => {
                unit.iter().for_each(|&k| taken[k] = true);
                out.push(unit.to_vec());
            }
            _ => {
                taken[i] = true;
                out.push(vec![i]);
            }
        }
    }
    out
}

/// The indices of GA's, PSO's and `milp`'s runs of `j`'s instance in
/// `todo`, when all three are there and share.
#[cfg(feature = "milp")]
fn shared_unit(todo: &[&Job], j: &Job) -> Option<[usize; 3]> {
    use crate::methods::shared;
    let same = |k: &Job| {
        !k.control && k.target == j.target && k.reading == j.reading && k.ir.instance == j.ir.instance && k.ir == j.ir
    };
    let find = |m: &str| todo.iter().position(|k| k.method == m && same(k));
    let unit = [find(shared::METHODS[0])?, find(shared::METHODS[1])?, find(shared::METHODS[2])?];
    (!j.control && shared::shares(&j.ir)).then_some(unit)
}

#[cfg(not(feature = "milp"))]
fn shared_unit(_: &[&Job], _: &Job) -> Option<[usize; 3]> {
    None
}

/// Runs one unit of [`units`]: each run's record, in the unit's order.
pub fn run_unit(jobs: &[&Job]) -> Vec<Result<RunRecord, SolveError>> {
    #[cfg(feature = "milp")]
    if let [ga, pso, milp] = jobs
        && [ga.method, pso.method, milp.method] == crate::methods::shared::METHODS
        && let Some(r) = crate::methods::shared::solve(&ga.ir)
    {
        return match r {
            Ok(outs) => jobs.iter().zip(&outs).map(|(j, o)| Ok(super::record(j, o))).collect(),
            Err(e) => jobs.iter().map(|_| Err(e.clone())).collect(),
        };
    }
    jobs.iter().map(|j| run(j)).collect()
}
