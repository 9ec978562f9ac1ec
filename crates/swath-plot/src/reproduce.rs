//! `swath reproduce`: the paper's section-4 simulations, their figures and a report.
//!
//! [`reproduce`] runs each of [`CASES`] (the built-in Euler-stepped scenarios), writes each run
//! folder, its `peaks.json` ([`crate::peaks`]), the analogue of each of the paper's figures
//! 7 to 12 as SVG and PNG with a caption naming the paper's figure, and `report.html`
//! ([`crate::report`]). Layout of the output folder:
//!
//! ```text
//! report.html
//! fig7-convex-paths.svg  fig7-convex-paths.png     (and fig8-convex-frames, fig9-convex-errors)
//! fig10-nonconvex-paths.svg …                      (fig11-nonconvex-frames, fig12-nonconvex-errors)
//! convex/      a run folder of `swath run` (trajectory.csv, errors.csv, …) and peaks.json
//! nonconvex/   the same for the non-convex case
//! ```
//!
//! The folder is built under a hidden temporary name beside it and renamed when complete; an
//! existing folder is replaced only if it holds a previous reproduction (a `report.html`).

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use swath_sim::record::{RunError, run_to_dir};
use swath_sim::scenario::{self, ScenarioError};

use crate::data::{self, RunData};
use crate::error::PlotError;
use crate::figures::{self, Figure};
use crate::peaks::{self, Track};
use crate::report::{self, CaseReport, FigureEntry};
use crate::{PlotOptions, write_atomic, write_svg_and_png};

/// One of the paper's simulated cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Case {
    /// Folder of its run and middle part of its figures' names: `convex`, `nonconvex`.
    pub key: &'static str,
    /// The built-in scenario run.
    pub scenario: &'static str,
    /// Heading in the report.
    pub title: &'static str,
    /// The paper's numbers of its paths, frames and errors figures.
    pub figures: [u32; 3],
    /// The paper's caption of each figure, with what its text says of it.
    pub paper: [&'static str; 3],
}

/// The paper's two cases (its section 4), in its order.
pub const CASES: [Case; 2] = [
    Case {
        key: "convex",
        scenario: "paper-convex-euler",
        title: "The convex case: an ellipse",
        figures: [7, 8, 9],
        paper: [
            "Fig. 7. Convex case: The paths for all robots. The wall is dotted, the leader trajectory is a \
             solid line and the follower trajectories are dashed. — \"The equation of the curve representing \
             the wall is y = 15+10sin(t), x = 20cos(t), the desired distance to it is d_w = 5 and desired \
             distance between robots is L = 4.\" \"Figure 7 shows that the robots follow their trajectories \
             well.\"",
            "Fig. 8. Convex case: The robots servoing in parallel formation with the moving frame plotted.",
            "Fig. 9. Convex case: The formation errors in distance and angle. — \"we can note that the \
             deviation from desired angle (Figure 9, right column) has two peaks. These correspond to where \
             the curvature of the ellipse is the highest.\"",
        ],
    },
    Case {
        key: "nonconvex",
        scenario: "paper-nonconvex-euler",
        title: "The non-convex case: a sine",
        figures: [10, 11, 12],
        paper: [
            "Fig. 10. Non-convex case: The paths for all robots. The wall is dotted, the leader trajectory is \
             a solid line and the follower trajectories are dashed. — \"The equation of the curve \
             representing the wall is y = 5+4sin(0.1x), the desired distance to it is d_w = 8 and desired \
             distance between robots is L = 6.\" \"our simulations show that the control works also in \
             non-convex situations.\"",
            "Fig. 11. Non-convex case: The robots servoing in parallel with the moving frame also plotted.",
            "Fig. 12. The formation errors in distance and angle. — \"The peaks in the plots of Figure 12 \
             correspond to the non-convex parts of the wall.\"",
        ],
    },
];

/// Why [`reproduce`] failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReproduceError {
    /// The output folder exists and does not hold a previous reproduction.
    #[error(
        "{0}: exists and is not the output of `swath reproduce` (no report.html); choose another --out or remove it"
    )]
    NotAReproduction(PathBuf),
    /// A file or folder could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// A built-in scenario did not load (a build defect).
    #[error("scenario {name}: {source}")]
    Scenario {
        /// The built-in's name.
        name: &'static str,
        /// The cause.
        source: ScenarioError,
    },
    /// A run failed.
    #[error("running {name}: {source}")]
    Run {
        /// The built-in's name.
        name: &'static str,
        /// The cause.
        source: RunError,
    },
    /// A figure or the peaks could not be made.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

/// Runs [`CASES`] and writes the figures, the runs and `report.html` into `out` (see the module
/// docs); returns the figures written (in paper order, SVG before PNG) and then `report.html`,
/// under their final paths. `progress` is told what is being done, one line at a time.
pub fn reproduce(out: &Path, progress: &mut dyn FnMut(&str)) -> Result<Vec<PathBuf>, ReproduceError> {
    let io_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ReproduceError::Io { path, source }
    };
    if out.exists() && !out.join("report.html").is_file() {
        return Err(ReproduceError::NotAReproduction(out.to_path_buf()));
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&parent).map_err(io_err(&parent))?;
    let name = out.file_name().map_or_else(|| "reproduce".into(), |n| n.to_string_lossy().into_owned());
    let partial = parent.join(format!(".{name}.partial-{}", std::process::id()));
    let _ = fs::remove_dir_all(&partial);
    fs::create_dir(&partial).map_err(io_err(&partial))?;
    let result = write_all(&partial, progress).and_then(|names| {
        if out.exists() {
            fs::remove_dir_all(out).map_err(io_err(out))?;
        }
        fs::rename(&partial, out).map_err(io_err(out))?;
        Ok(names.into_iter().map(|n| out.join(n)).collect())
    });
    if result.is_err() {
        let _ = fs::remove_dir_all(&partial);
    }
    result
}

/// Everything, into `dir`; the names written, relative to it.
fn write_all(dir: &Path, progress: &mut dyn FnMut(&str)) -> Result<Vec<String>, ReproduceError> {
    let opts = PlotOptions::default();
    let mut names = Vec::new();
    let mut runs = Vec::new();
    for case in &CASES {
        let (scenario, as_run) = scenario::load(case.scenario, &[], None)
            .map_err(|source| ReproduceError::Scenario { name: case.scenario, source })?;
        progress(&format!(
            "running {} ({} s simulated, {} control periods)",
            case.scenario, scenario.duration, scenario.steps
        ));
        let run_dir = dir.join(case.key);
        let robots = scenario.formation.followers + 1;
        run_to_dir(scenario.clone(), &as_run, &run_dir)
            .map_err(|source| ReproduceError::Run { name: case.scenario, source })?;
        let track = Track::read(&run_dir, robots)?;
        let peaks = peaks::analyse(&scenario, &track);
        if let Some(p) = &peaks {
            let mut json = serde_json::to_string_pretty(p).unwrap_or_default();
            json.push('\n');
            write_atomic(&run_dir.join("peaks.json"), json.as_bytes())?;
        }
        progress(&format!("drawing Fig. {}–{}", case.figures[0], case.figures[2]));
        let data = data::load(&run_dir)?;
        let mut figures = Vec::new();
        for (k, figure) in Figure::ALL.into_iter().enumerate() {
            let number = case.figures[k];
            let stem = format!("fig{number}-{}-{}", case.key, figure.stem());
            let png = write_figure(&data, figure, dir, &stem, &opts, &format!("Fig. {number}."))?;
            names.push(format!("{stem}.svg"));
            names.push(format!("{stem}.png"));
            figures.push(FigureEntry {
                number,
                figure,
                png,
                svg_name: format!("{stem}.svg"),
                paper: case.paper[k],
            });
        }
        let metrics_path = run_dir.join("metrics.json");
        let text = fs::read_to_string(&metrics_path)
            .map_err(|source| PlotError::from_open(&metrics_path, source))?;
        let metrics: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        runs.push((case, metrics, peaks, figures));
    }
    progress("writing report.html");
    let reports: Vec<CaseReport<'_>> = runs
        .iter()
        .map(|(case, metrics, peaks, figures)| CaseReport {
            title: case.title,
            scenario: case.scenario,
            scenario_text: scenario::builtin(case.scenario).unwrap_or_default(),
            run_dir: case.key,
            metrics,
            peaks: peaks.as_ref(),
            figures: figures.clone(),
        })
        .collect();
    write_atomic(&dir.join("report.html"), report::render(&reports).as_bytes())?;
    names.push("report.html".to_owned());
    Ok(names)
}

/// Draws `figure` of `data` as `<stem>.svg` and `<stem>.png` in `dir`, its caption starting
/// with `prefix`; returns the PNG's bytes.
fn write_figure(
    data: &RunData,
    figure: Figure,
    dir: &Path,
    stem: &str,
    opts: &PlotOptions,
    prefix: &str,
) -> Result<Vec<u8>, PlotError> {
    let picture = figures::RunFigure { figure, data, prefix: Some(prefix) };
    Ok(write_svg_and_png(&picture, (opts.width, opts.height), dir, stem)?.1)
}
