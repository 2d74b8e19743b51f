//! The control server of a run: `acrl status` and `acrl swap` requests answered, a reward or
//! feedback source swapped in as the role's next generation, and the old process stopped
//! once the new one has delivered.

use super::*;

impl Supervisor<'_> {
    /// A newer reward generation has delivered: the older ones go.
    pub(super) fn complete_reward_swap(&mut self, generation: u32) -> Result<(), SupervisorError> {
        if generation <= self.reward_generation && self.reward_generation != 0 {
            return Ok(());
        }
        let mut changed = false;
        for p in self.procs.iter_mut().filter(|p| p.role == Role::Reward && p.generation < generation) {
            if !p.retiring && p.exit.is_none() {
                p.retiring = true;
                kill(p, rustix::process::Signal::TERM);
                changed = true;
            }
        }
        if changed || generation > self.reward_generation {
            self.reward_generation = generation;
            if let Some(p) = self.procs.iter().find(|p| p.role == Role::Reward && p.generation == generation)
            {
                self.reward_code = source_code(self.plan, p.source.as_deref());
            }
            self.announce_sources()?;
        }
        Ok(())
    }

    /// Answers `acrl status` and carries out `acrl swap`.
    pub(super) fn serve_control(&mut self) -> Result<(), SupervisorError> {
        while let Some(request) =
            self.server.receive().map_err(|e| SupervisorError::ControlReceive { detail: format!("{e:?}") })?
        {
            let req = *request;
            let message = match req.kind {
                ControlRequest::STATUS => Ok(String::new()),
                ControlRequest::SWAP_REWARD => self.swap_reward(req.arg, req.command()),
                ControlRequest::SWAP_FEEDBACK => self.swap_feedback(req.arg, req.command()),
                kind => Err(SupervisorError::UnknownRequest { kind }),
            };
            let mut resp = self.status();
            match message {
                Ok(m) => {
                    resp.ok = 1;
                    resp.set_message(&m);
                }
                Err(e) => resp.set_message(&e.to_string()),
            }
            let _ = request.send_copy(resp);
        }
        Ok(())
    }

    pub(super) fn swap_reward(
        &mut self,
        code: u32,
        command: Option<&str>,
    ) -> Result<String, SupervisorError> {
        let source = match (code, command) {
            (EXTERNAL_SOURCE, Some(c)) => format!("{EXEC_PREFIX}{c}"),
            (EXTERNAL_SOURCE, None) => {
                return Err(SupervisorError::NoCommand { what: "reward" });
            }
            _ => u8::try_from(code)
                .ok()
                .and_then(RewardSource::from_code)
                .ok_or(SupervisorError::UnknownReward { code })?
                .name()
                .to_string(),
        };
        if self
            .procs
            .iter()
            .any(|p| p.role == Role::Reward && p.exit.is_none() && p.generation > self.reward_generation)
        {
            return Err(SupervisorError::SwapUnderWay);
        }
        self.slots.get_mut(&Role::Reward).expect("the reward role").source = Some(source.clone());
        self.spawn(Role::Reward)?;
        Ok(format!("starting a {source} reward process; the current one stops once it delivers"))
    }

    pub(super) fn swap_feedback(
        &mut self,
        code: u32,
        command: Option<&str>,
    ) -> Result<String, SupervisorError> {
        // A teacher of the user's takes the simulated teacher's place in the protocol.
        let users = match (code, command) {
            (EXTERNAL_SOURCE, Some(c)) => Some(format!("{EXEC_PREFIX}{c}")),
            (EXTERNAL_SOURCE, None) => return Err(SupervisorError::NoCommand { what: "feedback" }),
            _ => None,
        };
        let human = match users {
            Some(_) => HumanSource::Teacher,
            None => HumanSource::from_code(code).ok_or(SupervisorError::UnknownFeedback { code })?,
        };
        let name = self.plan.name.clone();
        // Whatever feedback process runs now goes; a new teacher takes over its state.
        for p in self.procs.iter_mut().filter(|p| p.role == Role::Feedback && p.exit.is_none()) {
            p.retiring = true;
            kill(p, rustix::process::Signal::TERM);
        }
        let slot = self
            .slots
            .entry(Role::Feedback)
            .or_insert_with(|| Slot::after_earlier_runs(self.dir, Role::Feedback));
        slot.restart_at = None;
        self.human = human;
        let message = match human {
            HumanSource::Teacher => {
                slot.stopped = false;
                let message = match &users {
                    Some(s) => format!("a {s} teacher takes over"),
                    None => "the simulated teacher takes over".to_string(),
                };
                slot.source = Some(users.unwrap_or_else(|| "teacher".into()));
                self.feedback_generation = slot.next_generation;
                self.spawn(Role::Feedback)?;
                message
            }
            HumanSource::Keyboard => {
                slot.stopped = true;
                self.feedback_generation = slot.next_generation;
                format!("waiting for a person: run `acrl feedback --run {name} --keyboard` in a terminal")
            }
            HumanSource::None => {
                slot.stopped = true;
                "no more human feedback".to_string()
            }
        };
        self.announce_sources()?;
        Ok(message)
    }

    pub(super) fn status(&self) -> ControlResponse {
        let mut resp = ControlResponse {
            tick: self.tick,
            steps: self.plan.cfg.run.steps,
            reward_source: self.reward_code,
            human_source: self.human.code(),
            mode: u32::from(self.plan.cfg.run.mode == Mode::Realtime),
            ..ControlResponse::default()
        };
        let mut n = 0;
        for p in self.procs.iter().filter(|p| p.exit.is_none() || p.finished).take(MAX_PROCESSES) {
            let state = if p.retiring {
                ProcessRow::RETIRING
            } else if p.finished {
                ProcessRow::FINISHED
            } else if p.ready {
                ProcessRow::RUNNING
            } else {
                ProcessRow::STARTING
            };
            let restarts = self.slots.get(&p.role).map_or(0, |s| s.restarts);
            resp.rows[n] = ProcessRow {
                tick: p.tick,
                role: p.role.code(),
                pid: p.child.id(),
                generation: p.generation,
                restarts,
                state,
                reserved: 0,
            };
            n += 1;
        }
        for (role, slot) in &self.slots {
            if n < MAX_PROCESSES && slot.restart_at.is_some() {
                resp.rows[n] = ProcessRow {
                    role: role.code(),
                    restarts: slot.restarts,
                    state: ProcessRow::DOWN,
                    ..Default::default()
                };
                n += 1;
            }
        }
        resp.n = n as u32;
        resp
    }
}
