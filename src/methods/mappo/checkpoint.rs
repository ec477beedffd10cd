//! Checkpoints of a trainer, as bytes (the CLI writes them): the weights
//! and Adam's moments in safetensors (f32, little-endian, `[out, in]`), and
//! a small JSON with the rest of the state: episodes, Adam's step counts,
//! the value normaliser and the learner's stream. Loading one and going on
//! gives the weights an uninterrupted run gives, bit for bit.
//!
//! The JSON state is the checkpoint's commit point: it names the policy
//! file and the train.csv rows it was written with by their SHA-256, so
//! that pieces of two checkpoints (a policy of episode 200 beside the state
//! of episode 104, another seed's train.csv, a truncated one) are refused
//! with the reason ([`policy_belongs`], [`train_rows`]), never trained on.

use super::log::TrainRow;
use super::nn::{Adam, Grads, Mlp};
use super::ppo::ValueNorm;
use super::train::Trainer;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

pub const CHECKPOINT_FORMAT: &str = "dlrc-mappo/2";
/// The format before the digests: read (its pieces cannot be checked
/// against each other, and the CLI says so), never written.
pub const LEGACY_FORMAT: &str = "dlrc-mappo/1";

/// The most episodes a checkpoint may claim: the catalogue's bound on the
/// `episodes` option.
const MAX_EPISODES: u64 = 10_000_000;
/// The most Adam steps a checkpoint may claim (far beyond any training;
/// exact in f64 for the bias correction).
const MAX_STEPS: u64 = 1 << 53;

/// The JSON half of a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub format: String,
    /// The fingerprint of the scenario instance it was trained on.
    pub instance: String,
    pub episodes: u64,
    pub actor_dims: Vec<usize>,
    pub critic_dims: Vec<usize>,
    pub heads: Vec<usize>,
    pub actor_steps: u64,
    pub critic_steps: u64,
    pub value_norm: [f64; 4],
    /// The learner's stream: seed (hex), stream, word position.
    pub rng_seed: String,
    pub rng_stream: u64,
    pub rng_word_pos: String,
    /// The best episode seen (`elite on`); absent otherwise, so the
    /// checkpoints of other options read as before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elite: Option<EliteState>,
    /// The SHA-256 of the `policy.safetensors` bytes this state was
    /// written with (absent only in [`LEGACY_FORMAT`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_sha256: Option<String>,
    /// The train.csv this state was written with (absent only in
    /// [`LEGACY_FORMAT`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub train: Option<TrainDigest>,
}

/// A train.csv as a state names it: its header and first `rows` rows, and
/// the SHA-256 of those lines as written (each ending in `\n`). Rows after
/// them are a later checkpoint's that was cut off before its state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainDigest {
    pub rows: u64,
    pub sha256: String,
}

/// SHA-256 as 64 lower-case hexadecimal digits.
pub fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// The first `lines` lines of `text` (each with its `\n`), where it has
/// that many.
fn first_lines(text: &str, lines: usize) -> Option<&str> {
    if lines == 0 {
        return Some("");
    }
    let end = text.match_indices('\n').nth(lines - 1)?.0;
    Some(&text[..=end])
}

/// The episode count a policy file records in its metadata (written since
/// [`CHECKPOINT_FORMAT`] 2), for the messages.
fn policy_episodes(bytes: &[u8]) -> Option<u64> {
    let (_, meta) = SafeTensors::read_metadata(bytes).ok()?;
    meta.metadata().as_ref()?.get("episodes")?.parse().ok()
}

/// Parses a checkpoint's JSON state, of this format or [`LEGACY_FORMAT`].
pub fn parse_state(json: &str) -> Result<State, String> {
    let state: State = serde_json::from_str(json).map_err(|e| format!("not a dlrc checkpoint state: {e}"))?;
    if state.format != CHECKPOINT_FORMAT && state.format != LEGACY_FORMAT {
        return Err(format!("checkpoint format `{}`, expected `{CHECKPOINT_FORMAT}`", state.format));
    }
    if state.format == CHECKPOINT_FORMAT && (state.policy_sha256.is_none() || state.train.is_none()) {
        return Err("state.json names no policy or train.csv digest (the checkpoint's pieces cannot be checked)".into());
    }
    Ok(state)
}

/// `Ok` when `policy` is the policy file `state` was written with (always
/// for [`LEGACY_FORMAT`], which names none); else why not.
pub fn policy_belongs(state: &State, policy: &[u8]) -> Result<(), String> {
    let Some(want) = &state.policy_sha256 else { return Ok(()) };
    if sha256(policy) == *want {
        return Ok(());
    }
    let of = policy_episodes(policy).map_or_else(String::new, |e| format!(" (of episode {e})"));
    Err(format!(
        "policy.safetensors{of} is not the policy state.json (of episode {}) was written with: the pieces of two checkpoints are mixed",
        state.episodes
    ))
}

/// The rows of train.csv (`csv`, header first) that belong to `state`, in
/// order, read by column name ([`super::log::decode`]): the first
/// [`TrainDigest::rows`], checked against the digest (for
/// [`LEGACY_FORMAT`], the rows of episodes up to the state's); else why
/// they do not.
pub fn train_rows(state: &State, csv: &str) -> Result<Vec<TrainRow>, String> {
    let Some(t) = &state.train else {
        let mut rows = super::log::decode(csv)?;
        rows.retain(|r| r.episode <= state.episodes);
        return Ok(rows);
    };
    let n = usize::try_from(t.rows).map_err(|_| "state.json claims too many train.csv rows".to_string())?;
    let have = csv.lines().count().saturating_sub(1);
    let Some(head) = first_lines(csv, n + 1) else {
        return Err(format!("train.csv has {have} rows, fewer than the {n} state.json was written with (truncated?)"));
    };
    if sha256(head.as_bytes()) != t.sha256 {
        return Err(format!(
            "train.csv's first {n} rows are not those state.json was written with (another run's, edited or replaced)"
        ));
    }
    super::log::decode(head)
}

/// [`super::select::Elite`] in a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EliteState {
    /// Joint actions, slot-major: device, heading and speed indices.
    pub actions: Vec<[u32; 3]>,
    /// Violations (devices and UAVs missed, infeasible link slots).
    pub violations: usize,
    pub energy_j: f64,
}

fn dims(net: &Mlp<f32>) -> Vec<usize> {
    let mut d = vec![net.inputs()];
    d.extend(net.layers.iter().map(|l| l.outputs()));
    d
}

fn bytes_of(xs: impl Iterator<Item = f32>) -> Vec<u8> {
    xs.flat_map(f32::to_le_bytes).collect()
}

/// Every tensor of a network-shaped set: (name, shape, bytes).
fn tensors(prefix: &str, w: &[faer::Mat<f32>], b: &[Vec<f32>], out: &mut Vec<(String, Vec<usize>, Vec<u8>)>) {
    for (l, (w, b)) in w.iter().zip(b).enumerate() {
        // Row-major `[out, in]`.
        let data = bytes_of((0..w.nrows()).flat_map(|i| (0..w.ncols()).map(move |j| (i, j))).map(|(i, j)| w[(i, j)]));
        out.push((format!("{prefix}.{l}.weight"), vec![w.nrows(), w.ncols()], data));
        out.push((format!("{prefix}.{l}.bias"), vec![b.len()], bytes_of(b.iter().copied())));
    }
}

fn net_parts(net: &Mlp<f32>) -> (Vec<faer::Mat<f32>>, Vec<Vec<f32>>) {
    (net.layers.iter().map(|l| l.w.clone()).collect(), net.layers.iter().map(|l| l.b.clone()).collect())
}

/// The checkpoint of a trainer: (safetensors bytes, JSON text), the state
/// naming the policy bytes and `train_csv` (the train.csv written with it,
/// header first, each line ending in `\n`) by their digests.
pub fn save(t: &Trainer, instance: &str, train_csv: &str) -> Result<(Vec<u8>, String), String> {
    let p = &t.policy.ppo;
    let mut ts = Vec::new();
    let (aw, ab) = net_parts(&p.actor);
    tensors("actor", &aw, &ab, &mut ts);
    let (cw, cb) = net_parts(&p.critic);
    tensors("critic", &cw, &cb, &mut ts);
    for (name, opt) in [("actor_adam", &p.actor_opt), ("critic_adam", &p.critic_opt)] {
        tensors(&format!("{name}.m"), &opt.m.w, &opt.m.b, &mut ts);
        tensors(&format!("{name}.v"), &opt.v.w, &opt.v.b, &mut ts);
    }
    let views: Vec<(String, TensorView<'_>)> = ts
        .iter()
        .map(|(n, s, d)| TensorView::new(Dtype::F32, s.clone(), d).map(|v| (n.clone(), v)))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    // One entry: safetensors writes its metadata in a HashMap's order,
    // which differs from process to process for two or more.
    let meta = std::iter::once(("episodes".to_string(), t.episodes.to_string())).collect();
    let st = safetensors::serialize(views, Some(meta)).map_err(|e| e.to_string())?;
    let v = t.policy.vnorm;
    let state = State {
        format: CHECKPOINT_FORMAT.into(),
        instance: instance.into(),
        episodes: t.episodes,
        actor_dims: dims(&p.actor),
        critic_dims: dims(&p.critic),
        heads: p.heads.clone(),
        actor_steps: p.actor_opt.t,
        critic_steps: p.critic_opt.t,
        value_norm: [v.beta, v.mean, v.mean_sq, v.debias],
        rng_seed: t.rng.get_seed().iter().map(|b| format!("{b:02x}")).collect(),
        rng_stream: t.rng.get_stream(),
        rng_word_pos: t.rng.get_word_pos().to_string(),
        elite: t.elite.as_ref().map(|e| EliteState {
            actions: e.actions.clone(),
            violations: e.key.0,
            energy_j: e.key.1,
        }),
        policy_sha256: Some(sha256(&st)),
        train: Some(TrainDigest {
            rows: train_csv.lines().count().saturating_sub(1) as u64,
            sha256: sha256(train_csv.as_bytes()),
        }),
    };
    let json = serde_json::to_string_pretty(&state).map_err(|e| e.to_string())? + "\n";
    Ok((st, json))
}

fn load_set(st: &SafeTensors<'_>, prefix: &str, w: &mut [faer::Mat<f32>], b: &mut [Vec<f32>]) -> Result<(), String> {
    for l in 0..w.len() {
        let get = |name: String, n: usize| -> Result<Vec<f32>, String> {
            let t = st.tensor(&name).map_err(|e| format!("{name}: {e}"))?;
            if t.dtype() != Dtype::F32 || t.data().len() != 4 * n {
                return Err(format!("{name}: expected {n} f32 values"));
            }
            let xs: Vec<f32> = t.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
            // A policy with a NaN or an infinity would train on NaN losses
            // and fly whatever its argmax of NaNs picks.
            if let Some(k) = xs.iter().position(|x| !x.is_finite()) {
                return Err(format!("{name}: value {k} is {}, not a finite number", xs[k]));
            }
            Ok(xs)
        };
        let (r, c) = (w[l].nrows(), w[l].ncols());
        let ws = get(format!("{prefix}.{l}.weight"), r * c)?;
        for i in 0..r {
            for j in 0..c {
                w[l][(i, j)] = ws[i * c + j];
            }
        }
        b[l] = get(format!("{prefix}.{l}.bias"), b[l].len())?;
    }
    Ok(())
}

/// The key a checkpoint of `method` (`mappo`, `drl-sc`) is trained
/// under: the run fingerprint of the instance as the method flies it, its
/// `checkpoint`, `episodes`, `backend` and `device` options left out (a
/// checkpoint is reused by a scenario that names it, may be trained on,
/// and one trained on a GPU is flown on faer).
pub fn learn_key(ir: &crate::ir::ScenarioIr, method: &str) -> String {
    let mut x = ir.clone();
    if let Some(o) = x.solver.options.get_mut(method) {
        o.remove("checkpoint");
        o.remove("episodes");
        // Where it was trained does not change what a checkpoint is.
        o.remove("backend");
        o.remove("device");
    }
    format!("{:016x}", x.run_fingerprint(method))
}

/// Restores a checkpoint into `t` (built for the same instance and
/// options); says why when it does not fit (a policy file the state was not
/// written with included).
pub fn load(t: &mut Trainer, safetensors_bytes: &[u8], json: &str, instance: &str) -> Result<(), String> {
    let state = parse_state(json)?;
    policy_belongs(&state, safetensors_bytes)?;
    if state.instance != instance {
        return Err("the checkpoint was trained on another scenario instance, with other options, or by an older learner (`ir::LEARNER_REVISION`)".into());
    }
    let p = &mut t.policy.ppo;
    if state.actor_dims != dims(&p.actor) || state.critic_dims != dims(&p.critic) || state.heads != p.heads {
        return Err("the checkpoint's network sizes differ from the scenario's options".into());
    }
    let st = SafeTensors::deserialize(safetensors_bytes).map_err(|e| format!("not a safetensors file: {e}"))?;
    let load_net = |net: &mut Mlp<f32>, prefix: &str| -> Result<(), String> {
        let (mut w, mut b) = net_parts(net);
        load_set(&st, prefix, &mut w, &mut b)?;
        for (l, layer) in net.layers.iter_mut().enumerate() {
            layer.w = w[l].clone();
            layer.b = b[l].clone();
        }
        Ok(())
    };
    load_net(&mut p.actor, "actor")?;
    load_net(&mut p.critic, "critic")?;
    let load_opt = |opt: &mut Adam<f32>, name: &str, steps: u64| -> Result<(), String> {
        let (m, v): (&mut Grads<f32>, &mut Grads<f32>) = (&mut opt.m, &mut opt.v);
        load_set(&st, &format!("{name}.m"), &mut m.w, &mut m.b)?;
        load_set(&st, &format!("{name}.v"), &mut v.w, &mut v.b)?;
        opt.t = steps;
        Ok(())
    };
    load_opt(&mut p.actor_opt, "actor_adam", state.actor_steps)?;
    load_opt(&mut p.critic_opt, "critic_adam", state.critic_steps)?;
    let [beta, mean, mean_sq, debias] = state.value_norm;
    let norm_ok = state.value_norm.iter().all(|x| x.is_finite())
        && (0.0..=1.0).contains(&beta)
        && (0.0..=1.0).contains(&debias)
        && mean_sq >= 0.0;
    if !norm_ok {
        return Err(format!(
            "the value normaliser {:?} is not one training leaves (finite, beta and debias in [0, 1], mean_sq >= 0)",
            state.value_norm
        ));
    }
    if state.episodes > MAX_EPISODES || state.actor_steps > MAX_STEPS || state.critic_steps > MAX_STEPS {
        return Err(format!(
            "the checkpoint claims {} episodes and {} / {} update steps, beyond what training can reach ({MAX_EPISODES} episodes)",
            state.episodes, state.actor_steps, state.critic_steps
        ));
    }
    // 32 bytes as 64 hex digits; anything else (a non-ASCII character, which
    // slicing by bytes would split) is refused before it is sliced.
    if state.rng_seed.len() != 64 || !state.rng_seed.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err("a malformed stream seed (expected 64 hexadecimal digits)".to_string());
    }
    t.policy.vnorm = ValueNorm { beta, mean, mean_sq, debias };
    let seed_bytes: Vec<u8> = (0..state.rng_seed.len() / 2)
        .map(|i| u8::from_str_radix(&state.rng_seed[2 * i..2 * i + 2], 16))
        .collect::<Result<_, _>>()
        .map_err(|_| "a malformed stream seed".to_string())?;
    let seed: [u8; 32] = seed_bytes.try_into().map_err(|_| "a stream seed of the wrong length".to_string())?;
    let mut rng = ChaCha8Rng::from_seed(seed);
    rng.set_stream(state.rng_stream);
    rng.set_word_pos(state.rng_word_pos.parse::<u128>().map_err(|_| "a malformed stream position".to_string())?);
    if let Some(e) = &state.elite {
        // Each index within its head (a replay of any other action is not
        // trained on, but the file would not be one training left).
        let heads = &t.policy.ppo.heads;
        let fits = e.actions.iter().all(|a| a.iter().zip(heads).all(|(k, n)| (*k as usize) < *n));
        if !fits || !e.energy_j.is_finite() || e.energy_j < 0.0 {
            return Err("the checkpoint's elite episode has an action beyond its head or a non-finite energy".into());
        }
    }
    t.elite = state.elite.map(|e| super::select::Elite { actions: e.actions, key: (e.violations, e.energy_j) });
    t.rng = rng;
    t.episodes = state.episodes;
    t.reload_backend();
    Ok(())
}
