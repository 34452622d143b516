//! The stage driver: advances any [`PipelineStage`] in chunks of steps with a progress bar (or,
//! without a terminal, a plain line a minute), writes a checkpoint every
//! `run.checkpoint_interval_s` of wall time, and stops at `--stop-at-step`.

use super::checkpoint::PipelineStage;
use super::{Goal, Pipeline};
use anyhow::{anyhow, Result};
use arcdem_core::contact::law::LawSpec;
use arcdem_core::World;
use indicatif::{ProgressBar, ProgressStyle};
use std::time::Instant;

/// Steps between progress updates (and the granularity of checkpoints and `--stop-at-step`).
const CHUNK: u64 = 200;

impl Pipeline {
    fn bar(&self, label: &str) -> ProgressBar {
        let bar = if self.quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(1000)
        };
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{label:>13} [{{bar:30}}] {{percent:>3}}% {{msg}} (elapsed {{elapsed}}, eta {{eta}})"
            ))
            .unwrap()
            .progress_chars("=> "),
        );
        bar
    }

    /// Drive `stage` until it is done. Returns false when stopped at `--stop-at-step` (with a
    /// checkpoint written). `law` is the law the world runs with, for the checkpoint.
    pub(super) fn drive<S: PipelineStage>(
        &self,
        goal: Goal,
        world: &mut World,
        stage: &mut S,
        law: &LawSpec,
    ) -> Result<bool> {
        let label = S::LABEL;
        let bar = self.bar(label);
        // no terminal (a background run writing to a log): a plain line every minute instead
        let plain = !self.quiet && bar.is_hidden();
        let mut last_line = Instant::now();
        let mut last_ckpt = Instant::now();
        while !stage.is_done() {
            let mut n = CHUNK;
            if let Some(stop) = self.stop_at_step {
                if world.step_index >= stop {
                    let law = stage.law_now().unwrap_or_else(|| law.clone());
                    self.save_checkpoint(goal, world, stage.snapshot(), &law)?;
                    bar.abandon();
                    return Ok(false);
                }
                n = n.min(stop - world.step_index);
            }
            stage
                .advance(world, n)
                .map_err(|e| anyhow!("{} stopped: {e}", S::ACTION))?;
            let p = stage.report(world);
            bar.set_position((p.fraction * 1000.0) as u64);
            if plain && last_line.elapsed().as_secs_f64() >= 60.0 {
                eprintln!(
                    "{label}: {:5.1} % step {} — {} [{:.0} s]",
                    100.0 * p.fraction,
                    world.step_index,
                    p.message,
                    self.elapsed()
                );
                last_line = Instant::now();
            }
            bar.set_message(p.message);
            if last_ckpt.elapsed().as_secs_f64() >= self.cfg.run.checkpoint_interval_s {
                let law = stage.law_now().unwrap_or_else(|| law.clone());
                self.save_checkpoint(goal, world, stage.snapshot(), &law)?;
                last_ckpt = Instant::now();
            }
        }
        bar.finish_and_clear();
        Ok(true)
    }

    /// A stage that ended without reaching its goal (not settled, not converged): write its
    /// checkpoint so that `arcdem resume DIR --set …` can go on, and return the error `why`
    /// (or the checkpoint's own error) for the caller to return.
    pub(super) fn give_up<S: PipelineStage>(
        &self,
        goal: Goal,
        world: &World,
        stage: &S,
        law: &LawSpec,
        why: String,
    ) -> anyhow::Error {
        let law = stage.law_now().unwrap_or_else(|| law.clone());
        match self.save_checkpoint(goal, world, stage.snapshot(), &law) {
            Ok(()) => anyhow!(why),
            Err(e) => e.context(why),
        }
    }
}
