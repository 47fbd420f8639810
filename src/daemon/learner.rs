//! The learner thread: a finished demonstration → cleaned route → learned reward → model saved
//! atomically → a planner for it handed to the planner thread; and model files loaded (the last
//! good one at start, any one on `ctl load-model`). It may take seconds; the control loop never
//! waits for it — it hears the result as a message.
//!
//! A failed run (too short, unusable, not reproduced, solver trouble) never touches
//! `model.json`: the previous model stays. A model that does not reproduce the demonstration is
//! still written, as `models/<stamp>.not-reproduced.json`, for study.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::{Duration, Instant};

use super::convert;
use super::messages::{LearnerMsg, LoadedModel, ModelInfo, PlannerMsg, ToIpc, WorkerReply};
use super::state_dir::{StateDir, stamp};
use super::stop::StopSignal;
use crate::control::mode::{LearnFailure, ModelLoadFailure, ModelSource};
use crate::diag::{self, EventKind, LearnProgress, LearnStage};
use crate::learn::clean::{CleanError, CleanOptions, Cleaned, clean_track, clean_untimed};
use crate::learn::grid::Grid as LearnGrid;
use crate::learn::learn::{LearnError, LearnOptions, Stage, Summary, learn};
use crate::learn::model::{Model, ModelError, write_atomic};

pub struct LearnerSetup {
    pub grid: LearnGrid,
    pub options: LearnOptions,
    pub clean: CleanOptions,
    pub state: StateDir,
    pub stop: StopSignal,
}

pub struct LearnerLinks {
    pub rx: Receiver<LearnerMsg>,
    pub control: SyncSender<WorkerReply>,
    pub planner: SyncSender<PlannerMsg>,
    pub ipc: SyncSender<ToIpc>,
}

/// Progress reports are published at most this often.
const PROGRESS_EVERY: Duration = Duration::from_millis(50);

pub fn run(setup: LearnerSetup, links: LearnerLinks) {
    let mut stashed: Option<PathBuf> = None;
    while let Ok(msg) = links.rx.recv() {
        match msg {
            LearnerMsg::Learn { demo } => {
                let result = learn_demo(&setup, &links, &demo);
                if links
                    .control
                    .send(WorkerReply::LearningFinished(result))
                    .is_err()
                {
                    return;
                }
            }
            LearnerMsg::StashLoad { path } => stashed = Some(path),
            LearnerMsg::LoadStashed => {
                let result = match stashed.take() {
                    Some(path) => load(&setup, &links, &path, ModelSource::Loaded),
                    None => Err(ModelLoadFailure::NotFound),
                };
                if links
                    .control
                    .send(WorkerReply::ModelLoaded(result))
                    .is_err()
                {
                    return;
                }
            }
            LearnerMsg::LoadAtStart { path } => {
                let result = load(&setup, &links, &path, ModelSource::Loaded);
                if links
                    .control
                    .send(WorkerReply::ModelLoaded(result))
                    .is_err()
                {
                    return;
                }
            }
            LearnerMsg::Shutdown => return,
        }
    }
}

fn say(links: &LearnerLinks, kind: EventKind, text: String) {
    let _ = links.ipc.send(ToIpc::Text { kind, text });
}

fn progress(
    links: &LearnerLinks,
    stage: LearnStage,
    order: u8,
    iteration: u32,
    t0: Instant,
    message: String,
) {
    let _ = links.ipc.try_send(ToIpc::Progress(LearnProgress {
        stage,
        order,
        iteration,
        elapsed_ms: u64::try_from(t0.elapsed().as_millis()).unwrap_or(u64::MAX),
        message,
    }));
}

/// What the summary of a model says, for the status.
pub fn model_info(m: &Model) -> Option<ModelInfo> {
    Some(ModelInfo {
        basis: match m.basis {
            crate::learn::basis::BasisKind::Legendre => diag::Basis::Legendre,
            crate::learn::basis::BasisKind::Indicator => diag::Basis::Indicator,
        },
        order: m.order.map_or(0, |o| u8::try_from(o).unwrap_or(u8::MAX)),
        reproduced: m.learned.reproduced,
        demo_cells: u32::try_from(m.demo_cells.len()).unwrap_or(u32::MAX),
        destination: convert::cell_from_learn(m.destination)?,
    })
}

/// The learn report (`apprentice learn`'s output and the daemon's `*.learn.json`): the
/// learner's summary, what cleaning did to the `samples` recorded, and where the model went.
pub fn learn_report(
    summary: &Summary,
    samples: usize,
    cleaned: &Cleaned,
    model: Option<&Path>,
) -> serde_json::Value {
    let mut json = serde_json::to_value(summary).unwrap_or(serde_json::Value::Null);
    if let Some(obj) = json.as_object_mut() {
        obj.insert(
            "cleaning".into(),
            serde_json::json!({
                "samples": samples,
                "outliers_dropped": cleaned.outliers.len(),
                "gaps_bridged": cleaned.gaps_bridged,
                "loops_removed": cleaned.loops_removed,
                "repeated_times": cleaned.repeated_times,
            }),
        );
        obj.insert(
            "model".into(),
            model.map_or(serde_json::Value::Null, |p| p.display().to_string().into()),
        );
    }
    json
}

fn learn_demo(
    setup: &LearnerSetup,
    links: &LearnerLinks,
    demo: &Path,
) -> Result<ModelInfo, LearnFailure> {
    let t0 = Instant::now();
    let fail = |f: LearnFailure, text: String| {
        say(
            links,
            EventKind::Learn,
            format!("learning failed: {text}; the previous model stays"),
        );
        progress(links, LearnStage::Failed, 0, 0, t0, text);
        Err(f)
    };
    progress(
        links,
        LearnStage::Preparing,
        0,
        0,
        t0,
        format!("cleaning {}", demo.display()),
    );
    let samples = match crate::learn::demo::read_csv(demo) {
        Ok(s) => s,
        Err(e) => return fail(LearnFailure::Io, e.to_string()),
    };
    let name = |i: usize| {
        samples.get(i).map_or_else(
            || format!("sample {i}"),
            |s| format!("{}:{}", demo.display(), s.line),
        )
    };
    let cleaned = if samples.iter().all(|s| s.t.is_some()) {
        let track: Vec<(f64, f64, f64)> = samples
            .iter()
            .map(|s| (s.t.unwrap_or(0.0), s.x, s.y))
            .collect();
        clean_track(&setup.grid, &track, &setup.clean)
    } else {
        let track: Vec<(f64, f64)> = samples.iter().map(|s| (s.x, s.y)).collect();
        clean_untimed(&setup.grid, &track, &setup.clean)
    };
    let cleaned = match cleaned {
        Ok(c) => c,
        Err(e @ (CleanError::TooShort { .. } | CleanError::TooFewCells { .. })) => {
            return fail(LearnFailure::TooShort, e.describe(&name));
        }
        Err(e) => return fail(LearnFailure::Unusable, e.describe(&name)),
    };
    let cells = cleaned.route.len();
    progress(
        links,
        LearnStage::Solving,
        0,
        0,
        t0,
        format!("route of {cells} cells"),
    );
    let mut last_report = Instant::now();
    let stop = setup.stop.clone();
    let learned = learn(&setup.grid, &cleaned.route, &setup.options, &mut |p| {
        if stop.is_requested() {
            return ControlFlow::Break(());
        }
        if last_report.elapsed() >= PROGRESS_EVERY {
            last_report = Instant::now();
            let stage = match p.stage {
                Stage::Verifying => LearnStage::Verifying,
                _ => LearnStage::Solving,
            };
            let order = p.order.map_or(0, |o| u8::try_from(o).unwrap_or(u8::MAX));
            progress(links, stage, order, p.iteration, t0, String::new());
        }
        ControlFlow::Continue(())
    });
    let learned = match learned {
        Ok(l) => l,
        Err(LearnError::Solver(e)) => return fail(LearnFailure::Solver, e.to_string()),
        Err(LearnError::Cancelled) => return fail(LearnFailure::Io, "stopped by shutdown".into()),
        Err(LearnError::Options(m)) => return fail(LearnFailure::Solver, m),
    };
    let name = stamp();
    let models = setup.state.models();
    progress(links, LearnStage::Saving, 0, 0, t0, String::new());
    // The models first: the learn report (below) names the file the model went to, so it is
    // written only once that file is whole (none when saving failed).
    let kept = models.join(format!("{name}.not-reproduced.json"));
    let saved: Result<PathBuf, String> = if learned.summary.reproduced {
        // The history copy first, then the one loaded at start: a crash between the two
        // leaves the previous model.json whole.
        [models.join(format!("{name}.json")), setup.state.model()]
            .into_iter()
            .try_for_each(|path| learned.model.save(&path).map_err(|e| e.to_string()))
            .map(|()| setup.state.model())
    } else {
        learned
            .model
            .save(&kept)
            .map(|()| kept.clone())
            .map_err(|e| e.to_string())
    };
    // The learn report, whatever the outcome: what `apprentice learn` prints.
    let report = learn_report(
        &learned.summary,
        samples.len(),
        &cleaned,
        saved.as_ref().ok().map(PathBuf::as_path),
    );
    if let Ok(json) = serde_json::to_string_pretty(&report) {
        let report = models.join(format!("{name}.learn.json"));
        if let Err(e) = write_atomic(&report, json.as_bytes()) {
            say(
                links,
                EventKind::Warning,
                format!("cannot write the learn report {}: {e}", report.display()),
            );
        }
    }
    if !learned.summary.reproduced {
        let kept_note = match &saved {
            Ok(path) => format!("model kept as {}", path.display()),
            Err(e) => format!("the model could not be kept: {e}"),
        };
        return fail(
            LearnFailure::NotReproduced,
            format!(
                "the learned policy does not reproduce the {cells}-cell demonstration ({kept_note})"
            ),
        );
    }
    if let Err(e) = saved {
        return fail(LearnFailure::Io, e);
    }
    let planner = match learned.model.planner() {
        Ok(p) => p,
        Err(e) => return fail(LearnFailure::Io, e.to_string()),
    };
    let Some(info) = model_info(&learned.model) else {
        return fail(
            LearnFailure::Io,
            "the model's destination is outside the grid".into(),
        );
    };
    let summary = &learned.summary;
    say(
        links,
        EventKind::Learn,
        format!(
            "learned the {cells}-cell route in {:.0} ms ({} basis, order {}, {} iterations); model saved to {}",
            summary.total_ms,
            summary.basis,
            summary.order.map_or("-".to_owned(), |o| o.to_string()),
            summary.iterations,
            setup.state.model().display()
        ),
    );
    progress(
        links,
        LearnStage::Succeeded,
        info.order,
        summary.iterations,
        t0,
        String::new(),
    );
    let boxed = Box::new(LoadedModel {
        model: learned.model,
        planner,
        info,
    });
    if links
        .planner
        .send(PlannerMsg::Model {
            source: ModelSource::Learned,
            model: boxed,
        })
        .is_err()
    {
        return Err(LearnFailure::Io);
    }
    Ok(info)
}

fn load(
    setup: &LearnerSetup,
    links: &LearnerLinks,
    path: &Path,
    source: ModelSource,
) -> Result<ModelInfo, ModelLoadFailure> {
    let fail = |f: ModelLoadFailure, text: String| {
        say(links, EventKind::Model, format!("model not loaded: {text}"));
        Err(f)
    };
    let model = match Model::load(path) {
        Ok(m) => m,
        Err(ModelError::Io { source: e, .. }) if e.kind() == std::io::ErrorKind::NotFound => {
            return fail(
                ModelLoadFailure::NotFound,
                format!("{} does not exist", path.display()),
            );
        }
        Err(e @ ModelError::Io { .. }) => return fail(ModelLoadFailure::Io, e.to_string()),
        Err(e) => return fail(ModelLoadFailure::Invalid, e.to_string()),
    };
    let g = setup.grid;
    let a = g.arena();
    let same_arena = model.arena == a;
    if model.grid.nx != g.nx() || model.grid.ny != g.ny() || !same_arena {
        return fail(
            ModelLoadFailure::GridMismatch,
            format!(
                "{} was made for a {}x{} grid over ({}, {})–({}, {}); this robot's is {}x{} over ({}, {})–({}, {})",
                path.display(),
                model.grid.nx,
                model.grid.ny,
                model.arena.xmin,
                model.arena.ymin,
                model.arena.xmax,
                model.arena.ymax,
                g.nx(),
                g.ny(),
                a.xmin,
                a.ymin,
                a.xmax,
                a.ymax
            ),
        );
    }
    let planner = match model.planner() {
        Ok(p) => p,
        Err(e) => return fail(ModelLoadFailure::Invalid, e.to_string()),
    };
    let Some(info) = model_info(&model) else {
        return fail(
            ModelLoadFailure::Invalid,
            "destination outside the grid".into(),
        );
    };
    // A model loaded by request becomes the one loaded at the next start.
    if path != setup.state.model()
        && let Err(e) = model.save(&setup.state.model())
    {
        say(
            links,
            EventKind::Warning,
            format!("model loaded, but not kept for the next start: {e}"),
        );
    }
    say(
        links,
        EventKind::Model,
        format!(
            "model loaded from {} ({} cells, destination {})",
            path.display(),
            info.demo_cells,
            info.destination
        ),
    );
    let boxed = Box::new(LoadedModel {
        model,
        planner,
        info,
    });
    if links
        .planner
        .send(PlannerMsg::Model {
            source,
            model: boxed,
        })
        .is_err()
    {
        return Err(ModelLoadFailure::Io);
    }
    Ok(info)
}
