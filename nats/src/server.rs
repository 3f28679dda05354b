//! A `nats-server` of our own on a free loopback port, with one user per process and the
//! subject permissions of [`crate::subjects::Subjects::permissions`]: what tests and
//! `rade --distributed` start, and stop when it is dropped (killed, never left running).

use std::io::Write;
use std::net::{Ipv4Addr, SocketAddrV4, TcpListener, TcpStream};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::subjects::Subjects;

/// Why a server could not be started.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ServerError {
    /// The binary is missing or could not run.
    #[error("cannot run nats-server ({0}); install Debian's nats-server package")]
    Spawn(std::io::Error),
    /// Writing its configuration failed.
    #[error("cannot write the nats-server configuration {0}: {1}")]
    Config(PathBuf, std::io::Error),
    /// It did not accept connections in time.
    #[error("nats-server did not listen on port {0} within {1:?}")]
    NotListening(u16, Duration),
}

/// One process's credentials.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct User {
    /// The process key (a platform id, or [`crate::MAIN`]); also the user name.
    pub process: String,
    /// Its password.
    pub password: String,
}

impl User {
    /// A user for `process` with a fresh random password.
    pub fn new(process: &str) -> Self {
        User {
            process: process.to_string(),
            password: uuid::Uuid::new_v4().simple().to_string(),
        }
    }
}

/// A running `nats-server`; killed when dropped.
#[derive(Debug)]
pub struct NatsServer {
    child: Option<Child>,
    port: u16,
    dir: PathBuf,
    config: PathBuf,
}

impl NatsServer {
    /// Starts one for agent platform `ap` on a free loopback port, with `users`.
    pub fn start(ap: &str, users: &[User]) -> Result<NatsServer, ServerError> {
        let port = free_port().map_err(ServerError::Spawn)?;
        let dir = std::env::temp_dir().join(format!("rade-nats-{}", uuid::Uuid::new_v4().simple()));
        std::fs::create_dir_all(&dir).map_err(|e| ServerError::Config(dir.clone(), e))?;
        let config = dir.join("nats.conf");
        let subjects = Subjects::new(ap);
        let mut text =
            format!("listen: 127.0.0.1:{port}\nmax_payload: 8MB\nauthorization {{\n  users = [\n");
        for u in users {
            text.push_str(&format!(
                "    {{ user: \"{}\", password: \"{}\", permissions: {} }}\n",
                u.process.replace('"', ""),
                u.password,
                subjects.permissions(&u.process)
            ));
        }
        text.push_str("  ]\n}\n");
        std::fs::File::create(&config)
            .and_then(|mut f| f.write_all(text.as_bytes()))
            .map_err(|e| ServerError::Config(config.clone(), e))?;
        let mut s = NatsServer {
            child: None,
            port,
            dir,
            config,
        };
        s.launch()?;
        Ok(s)
    }

    fn launch(&mut self) -> Result<(), ServerError> {
        let child = Command::new("nats-server")
            .arg("-c")
            .arg(&self.config)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .map_err(ServerError::Spawn)?;
        self.child = Some(child);
        let wait = Duration::from_secs(10);
        let until = Instant::now() + wait;
        while Instant::now() < until {
            if TcpStream::connect(SocketAddrV4::new(Ipv4Addr::LOCALHOST, self.port)).is_ok() {
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        self.stop();
        Err(ServerError::NotListening(self.port, wait))
    }

    /// Its URL.
    pub fn url(&self) -> String {
        format!("nats://127.0.0.1:{}", self.port)
    }

    /// Its process id.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// Kills it and waits for it.
    pub fn stop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// Kills it and starts it again on the same port (for tests of reconnection).
    pub fn restart(&mut self) -> Result<(), ServerError> {
        self.stop();
        self.launch()
    }
}

impl NatsServer {
    /// The folder of its configuration (removed when it is dropped).
    pub fn dir(&self) -> &std::path::Path {
        &self.dir
    }
}

impl Drop for NatsServer {
    fn drop(&mut self) {
        self.stop();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A loopback port nobody listens on right now.
fn free_port() -> std::io::Result<u16> {
    let l = TcpListener::bind(SocketAddrV4::new(Ipv4Addr::LOCALHOST, 0))?;
    Ok(l.local_addr()?.port())
}
