//! The page text that holds whatever the numbers: what cannot reproduce,
//! and why (`dlrc reproduce all` appends it to the results page).

/// The reasons that hold whatever the numbers: what cannot reproduce.
pub const CANNOT_REPRODUCE: &str = "\
## What reproduces and what cannot

- **The single-UAV row is below hover power.** The paper's DRL-SDR with one UAV uses
  0.56e5 J over 352 s: 159 W on average, below the 168.48 W the Zeng model needs just
  to hover. No schedule of this model can reach it; ours are above the model's floor by
  construction (the verifier recomputes every slot's energy).
- **A connected optimum cannot beat the disconnected one.** The energy is propulsion
  only, and keeping the links is a constraint added to the disconnected problem, so its
  optimum can never be lower. The paper's \"connected beats disconnected\" can only come
  from weaker disconnected baselines. Here `chain-offline` flies Greedy-offline's order
  with the links kept, but under the better of two splits and two hold rules and with its
  own pass points (each tried in a scratch flight), so its difference to `greedy-offline`
  is the price of the links mixed with those choices: with one UAV there is no link, and
  the difference is the choices alone.
- **The ISAC power cost is a cliff.** Under the documented readings both UAVs fly at the
  same altitude, the line of sight is the 0 deg sensing direction, and the sensing beams
  (92 of the 100 mW) carry the link for free up to a distance, beyond which it is
  infeasible: the link adds no energy until the chain must bend, then a lot. A smooth
  rise of energy with the threshold, as in the paper's Fig. 4, needs another reading
  (the sensitivity page runs three).
- **DRL-SDR and DRL-S&C** are in every build, but they train on every instance, so
  `dlrc reproduce` trains them only with `--learners`. The runs it trained stay in the
  results files, and a page regenerated without `--learners` shows a learner once every
  one of its runs of that grid is there. A grid without them says so. Fig. 2 trains 5
  learner seeds once, each beside its frozen-policy control (`--learners`, 230 s on 2
  cores, measured on 2026-12-25), and is regenerated from their checkpoints after that.
  docs/drl-sdr.md discusses the learners' Table III runs.
";
