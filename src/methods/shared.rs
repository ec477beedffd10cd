//! GA, PSO and `milp` on one instance, with the MILP's incumbents
//! (`incumbents searches`) taken from GA's and PSO's own runs instead of
//! searched again: the three outcomes of three separate solves, in the
//! time of the two searches and the MILP's own work. What `dlrc reproduce`
//! runs where a grid holds all three methods on an instance.

use super::milp::{self, Searches};
use super::offline::Searched;
use super::{SolveError, run_built};
use crate::catalogue::{self, Options};
use crate::ir::ScenarioIr;
use crate::model::Instance;
use crate::outcome::Outcome;

/// The methods [`solve`] runs, in the order of its outcomes.
pub const METHODS: [&str; 3] = ["ga", "pso", "milp"];

/// Whether `milp` on `ir` starts from GA's and PSO's plans
/// (`incumbents searches`) and the three fly the same instance (the
/// scenario's own hardware), so that [`solve`] gives what three solves do.
pub fn shares(ir: &ScenarioIr) -> bool {
    let Some(spec) = catalogue::method("milp") else { return false };
    let own = METHODS.iter().all(|m| catalogue::method(m).is_some_and(|s| s.available() && s.own_hardware()));
    own && Options { spec, values: ir.solver.options.get(spec.name) }.sym("incumbents") == "searches"
}

/// GA's, PSO's and `milp`'s outcomes on `ir`, each equal to its own
/// `methods::solve`; `None` where they do not share ([`shares`]).
pub fn solve(ir: &ScenarioIr) -> Option<Result<[Outcome; 3], SolveError>> {
    if !shares(ir) {
        return None;
    }
    let searches = Searches::of(ir)?;
    let spec = |m: &str| catalogue::method(m).ok_or_else(|| SolveError::UnknownMethod(m.to_string()));
    Some((|| {
        let inst = Instance::from_ir(ir);
        let mut ga = Searched::new(searches.ga.0.clone(), searches.ga.1);
        let ga_out = run_built(ir, &inst, spec("ga")?, &mut ga);
        let mut pso = Searched::new(searches.pso.0.clone(), searches.pso.1);
        let pso_out = run_built(ir, &inst, spec("pso")?, &mut pso);
        let (Some(ga_plan), Some(pso_plan)) = (ga.flown, pso.flown) else {
            return Err(SolveError::Unavailable("milp".into(), "GA or PSO flew no plan".into()));
        };
        let milp_spec = spec("milp")?;
        let o = Options { spec: milp_spec, values: ir.solver.options.get(milp_spec.name) };
        let mut m = milp::build_given(&o, ir, Some([ga_plan, pso_plan]));
        let milp_out = run_built(ir, &inst, milp_spec, m.as_mut());
        Ok([ga_out, pso_out, milp_out])
    })())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three shared outcomes are, schedule and report, those of three
    /// separate solves (a small quickstart instance with short searches).
    #[test]
    fn sharing_gives_what_three_solves_give() {
        let src = include_str!("../../scenarios/quickstart.dlr");
        let overrides: Vec<crate::sema::Override> = [
            "solver.ga.population=6",
            "solver.ga.generations=4",
            "solver.pso.particles=6",
            "solver.pso.iterations=4",
            "solver.milp.nodes=50",
        ]
        .iter()
        .map(|s| crate::sema::Override::parse(s).unwrap())
        .collect();
        let out = crate::compile_source("quickstart.dlr", src, &crate::source::MemoryLoader::default(), &overrides);
        assert!(!out.has_errors());
        let ir = &out.instances[0];
        assert!(shares(ir));
        let shared = solve(ir).unwrap().unwrap();
        // What milp is given is what it would search: each search's flown
        // plan is `search_plan`'s.
        let (s, inst) = (Searches::of(ir).unwrap(), Instance::from_ir(ir));
        let mut ga = Searched::new(s.ga.0.clone(), s.ga.1);
        run_built(ir, &inst, catalogue::method("ga").unwrap(), &mut ga);
        assert_eq!(ga.flown, Some(crate::methods::offline::search_plan(&inst, &s.ga.0, s.ga.1)));
        let mut pso = Searched::new(s.pso.0.clone(), s.pso.1);
        run_built(ir, &inst, catalogue::method("pso").unwrap(), &mut pso);
        assert_eq!(pso.flown, Some(crate::methods::offline::search_plan(&inst, &s.pso.0, s.pso.1)));
        for (m, o) in METHODS.iter().zip(&shared) {
            let alone = crate::methods::solve(ir, m).unwrap();
            assert_eq!(o.schedule, alone.schedule, "{m}");
            assert_eq!(o.method.notes, alone.method.notes, "{m}");
            assert_eq!(o.method.flew, alone.method.flew, "{m}");
        }
    }
}
