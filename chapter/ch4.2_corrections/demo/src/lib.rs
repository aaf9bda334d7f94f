//! Chapter 4.2's live demo: the PushT environment, its scripted expert and the chapter's
//! policies, built for `wasm32-unknown-unknown` and driven from the page.
//!
//! Nothing here re-implements the physics or the network: [`Demo`] wraps `pusht` and `nn`,
//! and the policy's input scaling is the artifact's (`Normalizer::apply` in `dagger.rs`),
//! read from the weights file's `norm.lo` and `norm.range` tensors.
//!
//! The exports are plain `extern "C"` functions of numbers and pointers (no wasm-bindgen),
//! so building needs only the rustup target, and the page's glue is a few lines of
//! JavaScript. A page makes one [`Demo`] per pane with `demo_new`; every other export takes
//! that handle. Weights travel as the bytes of a safetensors file, copied into a buffer
//! from `demo_alloc`.

use std::path::Path;

use nn::{MinMax, Mlp};
use pusht::{Action, Expert, Obs, Pose, PushTEnv, Step, ACT_DIM, OBS_DIM};

pub mod tune;

use tune::{Dataset, Tuner};

/// Length of [`Demo::state`].
pub const STATE_LEN: usize = 10;

/// What a step reports: the episode goes on.
pub const RUNNING: i32 = 0;
/// What a step reports: the episode ended without success (the step limit).
pub const FAILED: i32 = 1;
/// What a step reports: success latched.
pub const SUCCEEDED: i32 = 2;
/// What a policy step reports when no policy is loaded.
pub const NO_POLICY: i32 = -1;

/// The chapter's reactive policy: the artifact's min/max input scaling, then the MLP.
#[derive(Clone, Debug)]
pub struct Policy {
    net: Mlp,
    scale: MinMax<OBS_DIM>,
    /// The weights file's `round` metadata (e.g. "BC", "DAgger 2"), or empty.
    pub round: String,
}

impl Policy {
    /// Reads a policy from the bytes of the artifact's safetensors file; `source` names
    /// them in errors.
    pub fn from_safetensors(bytes: &[u8], source: &str) -> Result<Policy, String> {
        let loaded =
            Mlp::decode_safetensors(bytes, Path::new(source)).map_err(|e| e.to_string())?;
        let (ins, outs) = (loaded.mlp.input_dim(), loaded.mlp.output_dim());
        if (ins, outs) != (OBS_DIM, ACT_DIM) {
            return Err(format!(
                "{source}: the network maps {ins} inputs to {outs} outputs; a PushT policy maps \
                 {OBS_DIM} to {ACT_DIM} (is this the chapter's policy file?)"
            ));
        }
        let tensor = |name: &str| -> Result<[f32; OBS_DIM], String> {
            let found = loaded.extra.iter().find(|(n, _)| n == name);
            let values = found.map(|(_, v)| v.as_slice()).unwrap_or_default();
            values.try_into().map_err(|_| {
                format!(
                    "{source}: tensor `{name}` must hold {OBS_DIM} values (it holds {}); save \
                     the policy with the artifact, which writes its input scaling",
                    values.len()
                )
            })
        };
        let (lo, range) = (tensor("norm.lo")?, tensor("norm.range")?);
        let round = loaded.metadata.iter().find(|(k, _)| k == "round");
        let round = round.map(|(_, v)| v.clone()).unwrap_or_default();
        Ok(Policy {
            net: loaded.mlp,
            scale: MinMax { lo, range },
            round,
        })
    }

    /// The action for one observation, exactly as the artifact computes it.
    pub fn act(&self, obs: &Obs) -> [f32; ACT_DIM] {
        let y = self.net.forward(&self.scale.apply(obs), 1);
        [y[0], y[1]]
    }
}

/// One pane of the demo: an environment, the expert, and optionally a policy.
pub struct Demo {
    env: PushTEnv,
    expert: Expert,
    policy: Option<Policy>,
    last: Option<Step>,
    state: [f32; STATE_LEN],
    outline: [f32; 16],
    /// The last observation, action or (observation, action) pair the page asked for.
    pair: [f32; OBS_DIM + ACT_DIM],
    message: String,
}

impl Default for Demo {
    fn default() -> Self {
        Demo::new()
    }
}

impl Demo {
    /// A pane with the block at the goal and no policy.
    pub fn new() -> Demo {
        let mut demo = Demo {
            env: PushTEnv::new(),
            expert: Expert::new(),
            policy: None,
            last: None,
            state: [0.0; STATE_LEN],
            outline: [0.0; 16],
            pair: [0.0; OBS_DIM + ACT_DIM],
            message: String::new(),
        };
        demo.refresh();
        demo
    }

    /// Starts an episode from the block pose and pusher position given, clamped to a valid
    /// start (`PushTEnv::reset_to`): a dragged block that crosses a wall is moved back in.
    pub fn reset(&mut self, block: Pose, pusher: [f32; 2]) {
        self.env.reset_to(block, pusher);
        self.restart();
    }

    /// Starts an episode from the start state of `seed` (`PushTEnv::reset`).
    pub fn reset_seed(&mut self, seed: u64) {
        self.env.reset(seed);
        self.restart();
    }

    fn restart(&mut self) {
        self.expert.reset();
        self.last = None;
        self.refresh();
    }

    /// Replaces the pane's policy.
    pub fn load_policy(&mut self, policy: Policy) {
        self.policy = Some(policy);
    }

    /// The loaded policy, if any.
    pub fn policy(&self) -> Option<&Policy> {
        self.policy.as_ref()
    }

    /// One control step with the expert in control, its action clipped as the artifact's
    /// demos clip it. Returns [`RUNNING`], [`FAILED`] or [`SUCCEEDED`].
    pub fn step_expert(&mut self) -> i32 {
        let obs = self.env.obs();
        let action = self.expert.act(&obs).map(|a| a.clamp(-1.0, 1.0));
        self.apply(action)
    }

    /// One control step with the policy in control (as the artifact's evaluation: the
    /// policy alone). Returns [`RUNNING`], [`FAILED`], [`SUCCEEDED`] or [`NO_POLICY`].
    pub fn step_policy(&mut self) -> i32 {
        let Some(policy) = &self.policy else {
            return NO_POLICY;
        };
        let action = policy.act(&self.env.obs());
        self.apply(action)
    }

    /// The current observation.
    pub fn obs(&self) -> Obs {
        self.env.obs()
    }

    /// The expert's label for the current state, clipped as the artifact clips it. Asking
    /// moves the expert on (it keeps a phase), so ask once per state, as `dagger.rs` does.
    pub fn expert_label(&mut self) -> Action {
        self.expert.act(&self.env.obs()).map(|a| a.clamp(-1.0, 1.0))
    }

    /// The loaded policy's action for the current state, without stepping.
    pub fn policy_action(&self) -> Option<Action> {
        self.policy.as_ref().map(|p| p.act(&self.env.obs()))
    }

    /// One control step with `action` (a reader's: the pusher's velocity in m/s), clipped
    /// to [-1, 1] per axis. Returns the pair to record (the observation before the step and
    /// the clipped action, as `dagger.rs` records the expert's labels) and the outcome, or
    /// None when the episode was already over.
    pub fn step_action(&mut self, action: Action) -> Option<((Obs, Action), i32)> {
        if self.last.is_some_and(|s| s.done) {
            return None;
        }
        let action = action.map(|a| if a.is_nan() { 0.0 } else { a.clamp(-1.0, 1.0) });
        let obs = self.env.obs();
        Some(((obs, action), self.apply(action)))
    }

    fn apply(&mut self, action: [f32; ACT_DIM]) -> i32 {
        // After the end the physics would go on; the demo's episode is over.
        if self.last.is_some_and(|s| s.done) {
            return outcome(self.last);
        }
        self.last = Some(self.env.step(action));
        self.refresh();
        outcome(self.last)
    }

    fn refresh(&mut self) {
        let (b, p) = (self.env.block_pose(), self.env.pusher_pos());
        let (pos_err, ang_err) = self.env.errors();
        let flag = |on: bool| if on { 1.0 } else { 0.0 };
        let done = self.last.is_some_and(|s| s.done);
        self.state = [
            p[0],
            p[1],
            b.x,
            b.y,
            b.yaw,
            self.env.steps() as f32,
            flag(self.env.is_success()),
            flag(done),
            pos_err,
            ang_err,
        ];
    }

    /// pusher x, y; block x, y, yaw; control steps taken; success (0/1); done (0/1);
    /// position error (m); yaw error (rad).
    pub fn state(&self) -> &[f32; STATE_LEN] {
        &self.state
    }
}

fn outcome(last: Option<Step>) -> i32 {
    match last {
        Some(s) if s.success => SUCCEEDED,
        Some(s) if s.done => FAILED,
        _ => RUNNING,
    }
}

// The exports. Every pointer a page passes back came from `demo_new` or `demo_alloc`.

/// A new pane; free it with `demo_free`.
#[no_mangle]
pub extern "C" fn demo_new() -> *mut Demo {
    Box::into_raw(Box::new(Demo::new()))
}

/// Frees a pane from `demo_new`.
///
/// # Safety
/// `demo` came from `demo_new` and is not used again.
#[no_mangle]
pub unsafe extern "C" fn demo_free(demo: *mut Demo) {
    if !demo.is_null() {
        drop(Box::from_raw(demo));
    }
}

/// A buffer of `len` bytes for the page to fill (weights); free it with `demo_dealloc`.
#[no_mangle]
pub extern "C" fn demo_alloc(len: usize) -> *mut u8 {
    let mut buf = vec![0u8; len].into_boxed_slice();
    let ptr = buf.as_mut_ptr();
    std::mem::forget(buf);
    ptr
}

/// Frees a buffer from `demo_alloc`.
///
/// # Safety
/// `ptr` and `len` are those of one `demo_alloc` call, not freed before.
#[no_mangle]
pub unsafe extern "C" fn demo_dealloc(ptr: *mut u8, len: usize) {
    if !ptr.is_null() {
        drop(Box::from_raw(std::ptr::slice_from_raw_parts_mut(ptr, len)));
    }
}

/// Loads a policy from `len` safetensors bytes at `ptr`. Returns 0, or 1 with the reason
/// in `demo_message`.
///
/// # Safety
/// `demo` is a live pane; `ptr..ptr+len` is a buffer from `demo_alloc`.
#[no_mangle]
pub unsafe extern "C" fn demo_load_policy(demo: *mut Demo, ptr: *const u8, len: usize) -> i32 {
    let demo = &mut *demo;
    let bytes = std::slice::from_raw_parts(ptr, len);
    match Policy::from_safetensors(bytes, "the policy's weights") {
        Ok(policy) => {
            demo.message = policy.round.clone();
            demo.load_policy(policy);
            0
        }
        Err(message) => {
            demo.message = message;
            1
        }
    }
}

/// The pane's last message (a load error, or the loaded round's name): pointer to UTF-8.
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_message(demo: *const Demo) -> *const u8 {
    let demo = &*demo;
    demo.message.as_ptr()
}

/// Length in bytes of `demo_message`.
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_message_len(demo: *const Demo) -> usize {
    let demo = &*demo;
    demo.message.len()
}

/// Starts an episode from a block pose and pusher position (clamped to a valid start).
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_reset(demo: *mut Demo, bx: f32, by: f32, yaw: f32, px: f32, py: f32) {
    let demo = &mut *demo;
    demo.reset(Pose { x: bx, y: by, yaw }, [px, py]);
}

/// Starts an episode from the start state of `seed`.
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_reset_seed(demo: *mut Demo, seed: u64) {
    let demo = &mut *demo;
    demo.reset_seed(seed);
}

/// One control step by the expert; see [`Demo::step_expert`].
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_step_expert(demo: *mut Demo) -> i32 {
    let demo = &mut *demo;
    demo.step_expert()
}

/// One control step by the policy; see [`Demo::step_policy`].
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_step_policy(demo: *mut Demo) -> i32 {
    let demo = &mut *demo;
    demo.step_policy()
}

/// Runs the policy until the episode ends or `max_steps` steps were taken (one call per
/// rollout, for timing and tests). Returns the last step's outcome.
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_run_policy(demo: *mut Demo, max_steps: u32) -> i32 {
    let demo = &mut *demo;
    let mut result = RUNNING;
    for _ in 0..max_steps {
        result = demo.step_policy();
        if result != RUNNING {
            break;
        }
    }
    result
}

/// Runs the expert until the episode ends or `max_steps` steps were taken. Returns the
/// last step's outcome.
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_run_expert(demo: *mut Demo, max_steps: u32) -> i32 {
    let demo = &mut *demo;
    let mut result = RUNNING;
    for _ in 0..max_steps {
        result = demo.step_expert();
        if result != RUNNING {
            break;
        }
    }
    result
}

/// The T-block's outline (8 corners, x then y) at the pose given, into the pane's outline
/// buffer; returns a pointer to its 16 floats. The page draws the block and the goal with
/// the environment's own geometry.
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_outline(demo: *mut Demo, x: f32, y: f32, yaw: f32) -> *const f32 {
    let demo = &mut *demo;
    let corners = pusht::geom::t_outline_world(Pose { x, y, yaw });
    for (i, c) in corners.iter().enumerate() {
        (demo.outline[2 * i], demo.outline[2 * i + 1]) = (c[0], c[1]);
    }
    demo.outline.as_ptr()
}

/// Pointer to the pane's [`STATE_LEN`] state floats (see [`Demo::state`]).
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_state(demo: *const Demo) -> *const f32 {
    let demo = &*demo;
    demo.state.as_ptr()
}

// Human-gated DAgger: the reader's corrections, BC's demos and the fine-tuning.

/// Writes `values` into the pane's pair buffer; returns a pointer to it.
fn into_pair(demo: &mut Demo, values: &[f32]) -> *const f32 {
    demo.pair[..values.len()].copy_from_slice(values);
    demo.pair.as_ptr()
}

/// The current observation: a pointer to its 10 floats.
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_obs(demo: *mut Demo) -> *const f32 {
    let demo = &mut *demo;
    let obs = demo.obs();
    into_pair(demo, &obs)
}

/// The expert's label for the current state (see [`Demo::expert_label`]): a pointer to 2
/// floats.
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_expert_label(demo: *mut Demo) -> *const f32 {
    let demo = &mut *demo;
    let label = demo.expert_label();
    into_pair(demo, &label)
}

/// The policy's action for the current state, without stepping: a pointer to 2 floats, or
/// null with no policy.
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_policy_action(demo: *mut Demo) -> *const f32 {
    let demo = &mut *demo;
    match demo.policy_action() {
        Some(action) => into_pair(demo, &action),
        None => std::ptr::null(),
    }
}

/// One control step with the action `(ax, ay)` (see [`Demo::step_action`]); the pair
/// recorded is in the pane's pair buffer (`demo_pair`: 10 observation floats, then 2
/// action floats). Returns the outcome, or -2 when the episode was already over (no pair).
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_step_action(demo: *mut Demo, ax: f32, ay: f32) -> i32 {
    let demo = &mut *demo;
    match demo.step_action([ax, ay]) {
        Some(((obs, action), outcome)) => {
            demo.pair[..OBS_DIM].copy_from_slice(&obs);
            demo.pair[OBS_DIM..].copy_from_slice(&action);
            outcome
        }
        None => -2,
    }
}

/// The pane's pair buffer (12 floats).
///
/// # Safety
/// `demo` is a live pane.
#[no_mangle]
pub unsafe extern "C" fn demo_pair(demo: *const Demo) -> *const f32 {
    let demo = &*demo;
    demo.pair.as_ptr()
}

/// The distance from the goal of the block in `seed`'s start state (what decides whether
/// a start is near, where BC's demos began, or far).
#[no_mangle]
pub extern "C" fn demo_start_radius(seed: u64) -> f32 {
    let (block, _) = pusht::env::sample_start(seed);
    block.x.hypot(block.y)
}

/// A new, empty data set of (observation, action) pairs; free it with `data_free`.
#[no_mangle]
pub extern "C" fn data_new() -> *mut Dataset {
    Box::into_raw(Box::default())
}

/// Frees a data set from `data_new`.
///
/// # Safety
/// `data` came from `data_new` and is not used again.
#[no_mangle]
pub unsafe extern "C" fn data_free(data: *mut Dataset) {
    if !data.is_null() {
        drop(Box::from_raw(data));
    }
}

/// Appends BC's demos for `seed` (see [`tune::bc_demos`]). Returns the data set's length.
///
/// # Safety
/// `data` is a live data set.
#[no_mangle]
pub unsafe extern "C" fn data_push_bc_demos(
    data: *mut Dataset,
    seed: u64,
    r_max: f32,
    demos: u32,
) -> usize {
    let data = &mut *data;
    data.extend(tune::bc_demos(seed, r_max, demos as usize));
    data.len()
}

/// Appends `n` pairs of 12 floats each (10 observation, 2 action) from `ptr` (a buffer from
/// `demo_alloc`). Returns the data set's length.
///
/// # Safety
/// `data` is a live data set; `ptr` holds `n * 12` floats.
#[no_mangle]
pub unsafe extern "C" fn data_extend(data: *mut Dataset, ptr: *const f32, n: usize) -> usize {
    let data = &mut *data;
    let rows = std::slice::from_raw_parts(ptr, n * (OBS_DIM + ACT_DIM));
    for row in rows.chunks_exact(OBS_DIM + ACT_DIM) {
        let obs: Obs = row[..OBS_DIM].try_into().expect("10 floats");
        data.push((obs, [row[OBS_DIM], row[OBS_DIM + 1]]));
    }
    data.len()
}

/// A copy of a data set; free it with `data_free`.
///
/// # Safety
/// `data` is a live data set.
#[no_mangle]
pub unsafe extern "C" fn data_clone(data: *const Dataset) -> *mut Dataset {
    let data = &*data;
    Box::into_raw(Box::new(data.clone()))
}

/// The number of pairs in a data set.
///
/// # Safety
/// `data` is a live data set.
#[no_mangle]
pub unsafe extern "C" fn data_len(data: *const Dataset) -> usize {
    let data = &*data;
    data.len()
}

/// A tuner (see [`Tuner::new`]) from the policy of pane `from` on `data` (copied), named
/// by the `round_len` UTF-8 bytes at `round` (a buffer from `demo_alloc`). Returns null
/// when it cannot be made, with the reason in `from`'s `demo_message`.
///
/// # Safety
/// `from` is a live pane, `data` a live data set, `round..round+round_len` a buffer.
#[no_mangle]
pub unsafe extern "C" fn tuner_new(
    from: *mut Demo,
    data: *const Dataset,
    steps: u32,
    lr: f32,
    seed: u64,
    round: *const u8,
    round_len: usize,
) -> *mut Tuner {
    let (from, data) = (&mut *from, &*data);
    let round = String::from_utf8_lossy(std::slice::from_raw_parts(round, round_len));
    let made = match &from.policy {
        None => Err("the pane has no policy to start from".to_string()),
        Some(policy) => Tuner::new(policy, data, steps as usize, lr, seed, &round),
    };
    match made {
        Ok(tuner) => Box::into_raw(Box::new(tuner)),
        Err(message) => {
            from.message = message;
            std::ptr::null_mut()
        }
    }
}

/// Frees a tuner from `tuner_new`.
///
/// # Safety
/// `tuner` came from `tuner_new` and is not used again.
#[no_mangle]
pub unsafe extern "C" fn tuner_free(tuner: *mut Tuner) {
    if !tuner.is_null() {
        drop(Box::from_raw(tuner));
    }
}

/// Takes up to `k` Adam steps; returns the last batch's loss, or NaN when no step was left.
///
/// # Safety
/// `tuner` is a live tuner.
#[no_mangle]
pub unsafe extern "C" fn tuner_step(tuner: *mut Tuner, k: u32) -> f32 {
    let tuner = &mut *tuner;
    let mut loss = f32::NAN;
    for _ in 0..k {
        match tuner.step() {
            Some(l) => loss = l,
            None => break,
        }
    }
    loss
}

/// Adam steps taken so far.
///
/// # Safety
/// `tuner` is a live tuner.
#[no_mangle]
pub unsafe extern "C" fn tuner_taken(tuner: *const Tuner) -> u32 {
    let tuner = &*tuner;
    tuner.progress().0 as u32
}

/// Loads the policy as tuned so far into pane `into`.
///
/// # Safety
/// `tuner` is a live tuner and `into` a live pane.
#[no_mangle]
pub unsafe extern "C" fn tuner_load_into(tuner: *const Tuner, into: *mut Demo) {
    let (tuner, into) = (&*tuner, &mut *into);
    let policy = tuner.policy();
    into.message = policy.round.clone();
    into.load_policy(policy);
}

/// The pane's policy's parameters, every tensor in order (`w0, b0, w1, ...`), flattened
/// into a buffer from `demo_alloc` of `len` floats; returns how many it holds (0 with no
/// policy or a buffer too short). For comparing weights bit for bit.
///
/// # Safety
/// `demo` is a live pane; `ptr` holds `len` floats.
#[no_mangle]
pub unsafe extern "C" fn demo_policy_params(demo: *const Demo, ptr: *mut f32, len: usize) -> usize {
    let demo = &*demo;
    let Some(policy) = &demo.policy else { return 0 };
    let params = policy.net.params();
    let total: usize = params.iter().map(Vec::len).sum();
    if total > len {
        return 0;
    }
    let out = std::slice::from_raw_parts_mut(ptr, total);
    let mut at = 0;
    for p in params {
        out[at..at + p.len()].copy_from_slice(p);
        at += p.len();
    }
    total
}

/// Replaces the parameters of the pane's policy with the `len` floats at `ptr` (as
/// `demo_policy_params` gives them), keeping its layer sizes and input scaling, and names
/// it by the `name_len` UTF-8 bytes at `name`. Returns 0, or 1 with the reason in
/// `demo_message`.
///
/// # Safety
/// `demo` is a live pane; `ptr` holds `len` floats and `name` `name_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn demo_set_params(
    demo: *mut Demo,
    ptr: *const f32,
    len: usize,
    name: *const u8,
    name_len: usize,
) -> i32 {
    let demo = &mut *demo;
    let flat = std::slice::from_raw_parts(ptr, len);
    let name = String::from_utf8_lossy(std::slice::from_raw_parts(name, name_len)).into_owned();
    let Some(policy) = &demo.policy else {
        demo.message = "the pane has no policy whose parameters to replace".into();
        return 1;
    };
    let lens: Vec<usize> = policy.net.params().iter().map(Vec::len).collect();
    if lens.iter().sum::<usize>() != len {
        demo.message = format!(
            "{len} parameters do not fit a network of {} (layer sizes {:?})",
            lens.iter().sum::<usize>(),
            policy.net.sizes()
        );
        return 1;
    }
    let mut at = 0;
    let params: Vec<Vec<f32>> = lens
        .iter()
        .map(|&n| {
            at += n;
            flat[at - n..at].to_vec()
        })
        .collect();
    match Mlp::from_params(policy.net.sizes(), params) {
        Ok(net) => {
            let scale = policy.scale;
            demo.message = name.clone();
            demo.load_policy(Policy {
                net,
                scale,
                round: name,
            });
            0
        }
        Err(e) => {
            demo.message = e.to_string();
            1
        }
    }
}
