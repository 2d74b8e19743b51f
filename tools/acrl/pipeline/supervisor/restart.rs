//! The restart policy: a role process that exits is reaped, its dead node cleaned, and it is
//! started again by its policy with backoff, unless it fails the same way again and again, the
//! disk is full, or a swapped-in source failed before it delivered (the old one goes on).

use super::*;

impl Supervisor<'_> {
    /// Reaps exited processes and schedules restarts. An error ends the run.
    pub(super) fn reap(&mut self) -> Result<(), SupervisorError> {
        let crashed = self.collect_exits();
        self.schedule_restarts(crashed)
    }

    /// Reaps the processes that exited; returns those that ended before their work was done
    /// (not retiring, not finished), with how they ended.
    pub(super) fn collect_exits(&mut self) -> Vec<(Role, ExitStatus, bool)> {
        let mut crashed = Vec::new();
        let (ended, steps) = (self.run_ended(), self.plan.cfg.run.steps);
        // A person leaves the keyboard whenever they like.
        let keyboard = self.human == HumanSource::Keyboard;
        for i in 0..self.procs.len() {
            let p = &mut self.procs[i];
            if p.exit.is_some() {
                continue;
            }
            if let Ok(Some(status)) = p.child.try_wait() {
                p.exit = Some(status);
                // A process that finished before the run's last tick while the run goes on
                // was stopped from outside (a stray SIGTERM): it did not do its work.
                let person = keyboard && p.role == Role::Feedback;
                let cut_short = p.finished && p.finished_at < steps && !ended && !person;
                if !p.retiring && (!p.finished || cut_short) && !self.abandon_swap(i, status) {
                    crashed.push((self.procs[i].role, status, cut_short));
                }
            }
        }
        crashed
    }

    /// A reward process swapped in for a program of the user's that exited with an error
    /// before its swap was complete, while the process it was to replace still delivers: the
    /// swap is given up and the older source goes on. Whether it was. (Killed by a signal, it
    /// is restarted by its policy, as any role.)
    pub(super) fn abandon_swap(&mut self, i: usize, status: ExitStatus) -> bool {
        let p = &self.procs[i];
        if p.role != Role::Reward || !p.users() || status.signal().is_some() {
            return false;
        }
        let (generation, source) = (p.generation, p.source.clone().unwrap_or_default());
        let older = self
            .procs
            .iter()
            .find(|o| o.role == Role::Reward && o.generation < generation && o.exit.is_none() && !o.retiring);
        let Some(older) = older else { return false };
        let kept = older.source.clone();
        let name = kept.clone().unwrap_or_else(|| self.plan.cfg.run.reward.name().to_string());
        warn!(
            "the reward process swapped in ({source}) exited ({status}) before it delivered; \
             the swap is given up and the {name} source goes on:\n{}",
            log_tail(self.dir, Role::Reward)
        );
        self.slots.get_mut(&Role::Reward).expect("the reward role").source = kept;
        true
    }

    /// Schedules the restart of each crashed role by its policy, with backoff. An error ends
    /// the run.
    pub(super) fn schedule_restarts(
        &mut self,
        crashed: Vec<(Role, ExitStatus, bool)>,
    ) -> Result<(), SupervisorError> {
        for (role, status, cut_short) in crashed {
            // A full disk: restarting would fail the same way; the run stops with the cause.
            if status.code() == Some(NO_SPACE_EXIT.into()) {
                return Err(self.no_space_message(role));
            }
            // The dead process's ports must leave the services before its successor joins.
            ipc::cleanup_dead_nodes();
            self.same_failure(role, status, cut_short)?;
            let policy = self.plan.cfg.supervisor.policy(role.name());
            let slot = self.slots.get_mut(&role).expect("a started role");
            let users = slot.source.as_deref().is_some_and(|s| s.starts_with(EXEC_PREFIX));
            if let (Role::Reward, true, Some(fallback)) =
                (role, users, self.plan.cfg.supervisor.fallback_reward)
            {
                warn!(
                    "the reward process of the user's exited ({status}); \
                     the built-in {fallback} source takes over (supervisor.fallback_reward)"
                );
                slot.source = Some(fallback.name().to_string());
                slot.restart_at = Some(Instant::now());
                continue;
            }
            let allowed = match policy {
                RestartPolicy::Always => true,
                RestartPolicy::OnFailure => !status.success() || cut_short,
                RestartPolicy::Never => false,
            };
            if !allowed {
                if role == Role::Record {
                    warn!("the recorder exited ({status}); the run goes on without a recording");
                    slot.stopped = true;
                    // The arm no longer waits for it.
                    let now = now_ns();
                    self.recorded_out
                        .send(Recorded { header: Header::new(Recorded::UNRECORDED, now, now) })?;
                    continue;
                }
                return Err(SupervisorError::NotRestarted {
                    role,
                    status,
                    policy,
                    log: log_tail(self.dir, role),
                });
            }
            if slot.restarts >= self.plan.cfg.supervisor.max_restarts {
                return Err(SupervisorError::RestartLimit {
                    role,
                    status,
                    restarts: slot.restarts,
                    log: log_tail(self.dir, role),
                });
            }
            let sv = &self.plan.cfg.supervisor;
            let delay = (sv.backoff_ms * 2f64.powi(slot.failing.min(16) as i32)).min(sv.max_backoff_ms);
            slot.failing += 1;
            slot.restarts += 1;
            slot.restart_at = Some(Instant::now() + Duration::from_secs_f64(delay / 1e3));
            info!(
                "the {} process exited ({status}); restart {} of at most {} in {delay:.0} ms",
                role.name(),
                slot.restarts,
                self.plan.cfg.supervisor.max_restarts
            );
        }
        self.procs.retain(|p| p.exit.is_none() || !p.retiring);
        Ok(())
    }

    /// Counts a failure of `role` that ended its process with `status`; an error once the role
    /// has failed the same way (exit status and last log line) `supervisor.max_same_failures`
    /// times in a row without progress between. A process killed from outside (SIGKILL, or a
    /// stray SIGTERM) did not fail: it ends the row.
    pub(super) fn same_failure(
        &mut self,
        role: Role,
        status: ExitStatus,
        cut_short: bool,
    ) -> Result<(), SupervisorError> {
        let killed = cut_short || status.signal() == Some(Signal::KILL.as_raw());
        let failure = (!killed).then(|| format!("{status}: {}", last_message(self.dir, role)));
        let tick = self.procs.iter().filter(|p| p.role == role).map(|p| p.tick).max().unwrap_or(0);
        let limit = self.plan.cfg.supervisor.max_same_failures;
        let slot = self.slots.get_mut(&role).expect("a started role");
        let Some(failure) = failure else {
            slot.same_failures = 0;
            return Ok(());
        };
        if slot.last_failure.as_ref() == Some(&failure) && slot.same_failures > 0 {
            slot.same_failures += 1;
        } else {
            slot.same_failures = 1;
            slot.last_failure = Some(failure);
        }
        slot.failed_at_tick = tick;
        if slot.same_failures >= limit {
            let tail = log_tail(self.dir, role);
            let said = if tail.is_empty() { String::new() } else { format!(":\n{tail}") };
            return Err(SupervisorError::SameFailure { role, limit, status, said });
        }
        Ok(())
    }

    /// The one error of a run stopped by a full disk; its cause is the role's own message (its
    /// log's last line names the file and the free space), or, if the disk was too full for
    /// that line, the run folder and its free space.
    pub(super) fn no_space_message(&self, role: Role) -> SupervisorError {
        let said = last_message(self.dir, role);
        let cause =
            if said.contains("no space left") { said } else { storage::NoSpace::at(self.dir).to_string() };
        SupervisorError::NoSpace { role, cause }
    }

    /// Starts the restarts whose time has come; returns how many.
    pub(super) fn restart_due(&mut self) -> Result<usize, SupervisorError> {
        let now = Instant::now();
        let due: Vec<Role> = self
            .slots
            .iter()
            .filter(|(_, s)| s.restart_at.is_some_and(|t| t <= now))
            .map(|(r, _)| *r)
            .collect();
        for &role in &due {
            self.slots.get_mut(&role).expect("a slot").restart_at = None;
            self.spawn(role)?;
        }
        Ok(due.len())
    }
}
