//! What fails in a run's iceoryx2 domain, each naming the variable, node or service at fault,
//! with iceoryx2's own reason (its error, as it prints it).

/// An iceoryx2 setup, port or transfer that failed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum IpcError {
    /// `ACRL_IPC_ROOT` or `ACRL_IPC_PREFIX` holds what iceoryx2 does not accept.
    #[error("{var}={value}: not a {what} iceoryx2 accepts ({reason})")]
    Domain { var: &'static str, value: String, what: &'static str, reason: String },
    /// A node or service name that iceoryx2 does not accept.
    #[error("invalid {what} name {name}: {reason}")]
    Name { what: &'static str, name: String, reason: String },
    /// The process's node could not be created.
    #[error("cannot create iceoryx2 node {node}: {reason}")]
    Node { node: String, reason: String },
    /// The service carries another payload layout: another build of acrl uses the run's name.
    #[error(
        "service {service} carries another payload layout than this build's {type_name}: \
         a process of a different acrl build is using run '{run}'; stop it, or run under another --name"
    )]
    Layout { service: String, type_name: &'static str, run: String },
    /// The service was made with other settings (another build of acrl).
    #[error("service {service} was created with other settings by another acrl build ({reason})")]
    Settings { service: String, reason: String },
    /// The run takes no more watchers.
    #[error("run '{run}' has as many watchers as it takes ({max}): leave one first")]
    Watchers { run: String, max: usize },
    /// A service could not be opened, or a port on it made or used (`action`: what was
    /// being done, e.g. "publish on").
    #[error("cannot {action} {service}: {reason}")]
    Port { action: &'static str, service: String, reason: String },
}

impl IpcError {
    /// A port error of `action` on `service`, with iceoryx2's `reason`.
    pub(super) fn port(
        action: &'static str,
        service: impl Into<String>,
        reason: impl std::fmt::Debug,
    ) -> Self {
        Self::Port { action, service: service.into(), reason: format!("{reason:?}") }
    }
}

/// For the callers that still report messages (the supervisor, the commands).
impl From<IpcError> for String {
    fn from(e: IpcError) -> Self {
        e.to_string()
    }
}
