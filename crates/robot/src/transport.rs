//! Where a device is and the byte link to it: a serial port (`tokio-serial`) or
//! a TCP connection to a simulator (`tcp://host:port`).

use std::fs::File;
use std::io;
use std::os::fd::AsFd;
use std::pin::Pin;
use std::task::{Context, Poll};
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::TcpStream;
use tokio_serial::{SerialPort, SerialPortBuilderExt, SerialStream};

use crate::error::{Result, RobotError};

/// How long opening a device or connecting may take.
const OPEN_TIMEOUT: Duration = Duration::from_secs(3);

/// A device address: a serial device path or a TCP server.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Endpoint {
    /// A serial device, e.g. `/dev/ttyUSB0` or a pseudo-terminal `/dev/pts/3`.
    Serial(String),
    /// A TCP server, `host:port` (what follows `tcp://`).
    Tcp(String),
}

impl Endpoint {
    /// Reads `tcp://host:port` or a device path.
    pub fn parse(s: &str) -> Result<Endpoint> {
        let s = s.trim();
        if let Some(rest) = s.strip_prefix("tcp://") {
            let ok = rest
                .rsplit_once(':')
                .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok());
            return if ok {
                Ok(Endpoint::Tcp(rest.to_string()))
            } else {
                Err(RobotError::BadAddress(s.to_string()))
            };
        }
        if s.is_empty() || s.contains("://") {
            return Err(RobotError::BadAddress(s.to_string()));
        }
        Ok(Endpoint::Serial(s.to_string()))
    }
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Endpoint::Serial(p) => f.write_str(p),
            Endpoint::Tcp(a) => write!(f, "tcp://{a}"),
        }
    }
}

enum Inner {
    Serial(SerialStream),
    Tcp(TcpStream),
}

/// An open byte link to a device.
pub struct Link {
    inner: Inner,
    endpoint: Endpoint,
}

fn serial_error(port: &str, e: tokio_serial::Error) -> RobotError {
    let port = port.to_string();
    match e.kind {
        // serialport reports EBUSY and a held lock as NoDevice.
        tokio_serial::ErrorKind::NoDevice => RobotError::Busy { port },
        tokio_serial::ErrorKind::Io(io::ErrorKind::NotFound) => RobotError::NoDevice { port },
        _ => RobotError::Open {
            port,
            message: e.description,
        },
    }
}

impl Link {
    /// Opens the endpoint; a serial port at `baud`, 8N1, locked for this process.
    pub async fn open(endpoint: &Endpoint, baud: u32) -> Result<Link> {
        let inner = match endpoint {
            Endpoint::Serial(path) => {
                if !std::path::Path::new(path).exists() {
                    return Err(RobotError::NoDevice { port: path.clone() });
                }
                let port = tokio_serial::new(path, baud)
                    .open_native_async()
                    .map_err(|e| serial_error(path, e))?;
                Inner::Serial(port)
            }
            Endpoint::Tcp(addr) => {
                let stream = tokio::time::timeout(OPEN_TIMEOUT, TcpStream::connect(addr))
                    .await
                    .map_err(|_| RobotError::Open {
                        port: endpoint.to_string(),
                        message: "connection timed out".into(),
                    })?
                    .map_err(|e| RobotError::Open {
                        port: endpoint.to_string(),
                        message: e.to_string(),
                    })?;
                // Small packets must go out at once, as on a serial line.
                stream.set_nodelay(true)?;
                Inner::Tcp(stream)
            }
        };
        Ok(Link {
            inner,
            endpoint: endpoint.clone(),
        })
    }

    /// Where this link goes.
    pub fn endpoint(&self) -> &Endpoint {
        &self.endpoint
    }

    /// Whether the link has a baud rate (a serial port).
    pub fn is_serial(&self) -> bool {
        matches!(self.inner, Inner::Serial(_))
    }

    /// Switches a serial port's rate; nothing for TCP.
    pub fn set_baud(&mut self, baud: u32) -> Result<()> {
        if let Inner::Serial(s) = &mut self.inner {
            s.set_baud_rate(baud)
                .map_err(|e| serial_error(&self.endpoint.to_string(), e))?;
        }
        Ok(())
    }

    /// A second handle on the same descriptor, for the last bytes written
    /// synchronously when the driver is dropped outside a runtime.
    pub fn duplicate(&self) -> io::Result<File> {
        let fd = match &self.inner {
            Inner::Serial(s) => {
                use std::os::fd::{AsRawFd, BorrowedFd};
                // SAFETY: the descriptor is open for the life of `s`, which
                // outlives this call; try_clone_to_owned dup()s it.
                unsafe { BorrowedFd::borrow_raw(s.as_raw_fd()) }.try_clone_to_owned()?
            }
            Inner::Tcp(t) => t.as_fd().try_clone_to_owned()?,
        };
        Ok(File::from(fd))
    }
}

impl AsyncRead for Link {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        match &mut self.get_mut().inner {
            Inner::Serial(s) => Pin::new(s).poll_read(cx, buf),
            Inner::Tcp(t) => Pin::new(t).poll_read(cx, buf),
        }
    }
}

impl AsyncWrite for Link {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        match &mut self.get_mut().inner {
            Inner::Serial(s) => Pin::new(s).poll_write(cx, buf),
            Inner::Tcp(t) => Pin::new(t).poll_write(cx, buf),
        }
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        match &mut self.get_mut().inner {
            Inner::Serial(s) => Pin::new(s).poll_flush(cx),
            Inner::Tcp(t) => Pin::new(t).poll_flush(cx),
        }
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        match &mut self.get_mut().inner {
            Inner::Serial(s) => Pin::new(s).poll_shutdown(cx),
            Inner::Tcp(t) => Pin::new(t).poll_shutdown(cx),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_parse() {
        assert_eq!(
            Endpoint::parse("tcp://127.0.0.1:8101").unwrap(),
            Endpoint::Tcp("127.0.0.1:8101".into())
        );
        assert_eq!(
            Endpoint::parse("/dev/ttyUSB0").unwrap(),
            Endpoint::Serial("/dev/ttyUSB0".into())
        );
        for bad in [
            "",
            "tcp://",
            "tcp://host",
            "tcp://:80",
            "tcp://h:99999",
            "udp://h:1",
        ] {
            assert!(Endpoint::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(
            Endpoint::parse("tcp://localhost:8101").unwrap().to_string(),
            "tcp://localhost:8101"
        );
    }

    #[tokio::test]
    async fn a_missing_device_is_a_clear_error() {
        let e = Link::open(
            &Endpoint::Serial("/dev/cataglyph-no-such-port".into()),
            9600,
        )
        .await
        .err()
        .unwrap();
        assert!(matches!(e, RobotError::NoDevice { .. }), "{e}");
    }
}
