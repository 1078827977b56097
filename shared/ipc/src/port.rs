//! The error of every port operation of either side: a service that could not be opened, or a
//! port step iceoryx2 refused, named.
//!
//! ```
//! use frictiond_ipc::port::{port, PortError};
//! let r: Result<(), std::io::Error> = Err(std::io::Error::other("refused"));
//! let e = port("sensor send", r).unwrap_err();
//! assert_eq!(e.to_string(), "iceoryx2 sensor send: refused");
//! assert!(matches!(e, PortError::Port { what: "sensor send", .. }));
//! ```

use crate::services::OpenServiceError;

/// Why a port could not be opened or used.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
    /// A service could not be opened or created, or a stream's writer is taken.
    #[error(transparent)]
    Service(#[from] OpenServiceError),
    /// A port could not be created, or a send, receive or wait failed.
    #[error("iceoryx2 {what}: {source}")]
    Port {
        /// What failed.
        what: &'static str,
        /// What iceoryx2 reported.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// Names the failed step of an iceoryx2 result.
pub fn port<T, E>(what: &'static str, r: Result<T, E>) -> Result<T, PortError>
where
    E: std::error::Error + Send + Sync + 'static,
{
    r.map_err(|e| PortError::Port {
        what,
        source: Box::new(e),
    })
}
