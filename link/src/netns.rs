//! Two "hosts" on one machine, for the two-host test and `spoac bench link`:
//! two network namespaces joined by a veth pair, each with a holder process
//! whose mount namespace has its own `/dev/shm` and `/tmp/iceoryx2`, so that
//! the only way between them is the network. Commands run on a host through
//! `nsenter` into the holder's namespaces ([`Hosts::command`]). Everything —
//! the processes in them, the namespaces, the veth pair — goes on drop.
//!
//! Needs root (CAP_SYS_ADMIN and CAP_NET_ADMIN), `ip` (iproute2) and `nsenter`
//! (util-linux); [`Hosts::make`] says which is missing. Addresses exist only
//! inside the two namespaces, so nothing on the machine's own network changes.

use std::ffi::OsStr;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The robot's address inside the robot's namespace.
pub const ROBOT_ADDRESS: &str = "10.77.0.1";
/// The other host's address inside its namespace.
pub const OFFBOARD_ADDRESS: &str = "10.77.0.2";

/// Mounts the host's own shared memory and iceoryx2 directory, says so, and holds them.
const HOLD_OWN_SHARED_MEMORY: &str = "mount -t tmpfs tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 \
     && mount -t tmpfs tmpfs /tmp/iceoryx2 && echo held && exec sleep 1000000";

/// Which of the two.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Host {
    /// The robot's (the executive's) host.
    Robot,
    /// The planner's host.
    Offboard,
}

/// Two network namespaces joined by a veth pair, with a holder on each.
#[derive(Debug)]
pub struct Hosts {
    names: [String; 2],
    devices: [String; 2],
    holders: Vec<Child>,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let output = Command::new("ip").args(args).output().map_err(|e| format!("ip: {e}"))?;
    if output.status.success() {
        Ok(())
    } else {
        Err(format!("ip {}: {}", args.join(" "), String::from_utf8_lossy(&output.stderr).trim()))
    }
}

impl Hosts {
    /// Makes both, named after `tag` (a few characters: interface names have 15).
    pub fn make(tag: &str) -> Result<Hosts, String> {
        Command::new("nsenter").arg("--version").output().map_err(|e| format!("nsenter (util-linux): {e}"))?;
        let names = [format!("spoac-{tag}-r"), format!("spoac-{tag}-o")];
        let devices = [format!("sp{tag}r"), format!("sp{tag}o")];
        let mut hosts = Hosts { names, devices, holders: Vec::new() };
        ip(&["netns", "add", &hosts.names[0]])?;
        ip(&["netns", "add", &hosts.names[1]])?;
        ip(&["link", "add", &hosts.devices[0], "type", "veth", "peer", "name", &hosts.devices[1]])?;
        for (i, address) in [ROBOT_ADDRESS, OFFBOARD_ADDRESS].into_iter().enumerate() {
            let (ns, dev) = (&hosts.names[i], &hosts.devices[i]);
            ip(&["link", "set", dev, "netns", ns])?;
            ip(&["-n", ns, "addr", "add", &format!("{address}/24"), "dev", dev])?;
            ip(&["-n", ns, "link", "set", dev, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        for i in 0..2 {
            let mut holder = Command::new("ip")
                .args(["netns", "exec", &hosts.names[i], "sh", "-c", HOLD_OWN_SHARED_MEMORY])
                .stdout(Stdio::piped())
                .spawn()
                .map_err(|e| format!("ip netns exec: {e}"))?;
            let mut said = String::new();
            let stdout = holder.stdout.take().expect("piped");
            let read = std::io::BufRead::read_line(&mut std::io::BufReader::new(stdout), &mut said);
            hosts.holders.push(holder);
            if read.is_err() || said.trim() != "held" {
                return Err(format!("{}: could not mount its own /dev/shm and /tmp/iceoryx2", hosts.names[i]));
            }
        }
        Ok(hosts)
    }

    /// The network namespace's name.
    pub fn namespace(&self, host: Host) -> &str {
        &self.names[host as usize]
    }

    /// The host's end of the veth pair.
    pub fn device(&self, host: Host) -> &str {
        &self.devices[host as usize]
    }

    /// `program` to run on `host`: in its network and mount namespaces.
    pub fn command(&self, host: Host, program: impl AsRef<OsStr>) -> Command {
        let mut command = Command::new("nsenter");
        command.args(["-t", &self.holders[host as usize].id().to_string(), "-m", "-n"]).arg(program);
        command
    }

    /// Takes `host`'s end of the link down (`up = false`) or up again.
    pub fn set_link(&self, host: Host, up: bool) -> Result<(), String> {
        ip(&["-n", self.namespace(host), "link", "set", self.device(host), if up { "up" } else { "down" }])
    }

    /// Bytes `host` has sent on its end of the veth pair.
    pub fn sent_bytes(&self, host: Host) -> Result<u64, String> {
        let path = format!("/sys/class/net/{}/statistics/tx_bytes", self.device(host));
        let output = self.command(host, "cat").arg(&path).output().map_err(|e| format!("{path}: {e}"))?;
        String::from_utf8_lossy(&output.stdout).trim().parse().map_err(|e| format!("{path}: {e}"))
    }

    /// The host goes as a machine does that loses its power: every process on
    /// it is killed (SIGKILL), and its shared memory and iceoryx2 directory are
    /// emptied, as a reboot would. The namespaces stay, so a group can be
    /// started on it again ("the machine came back", or its replacement).
    pub fn crash(&self, host: Host) -> Result<(), String> {
        let holder = self.holders[host as usize].id();
        self.kill_all_but(host, Some(holder));
        let output = self
            .command(host, "sh")
            .args(["-c", "rm -rf /dev/shm/* /tmp/iceoryx2/*"])
            .output()
            .map_err(|e| format!("nsenter: {e}"))?;
        if output.status.success() {
            Ok(())
        } else {
            Err(format!("emptying /dev/shm: {}", String::from_utf8_lossy(&output.stderr).trim()))
        }
    }

    /// Kills what still runs in `host`'s network namespace, but `spare`.
    fn kill_all_but(&self, host: Host, spare: Option<u32>) {
        if let Ok(pids) = Command::new("ip").args(["netns", "pids", self.namespace(host)]).output() {
            let pids = String::from_utf8_lossy(&pids.stdout);
            for pid in pids.split_whitespace().filter(|pid| pid.parse::<u32>().ok() != spare) {
                let _ = Command::new("kill").args(["-KILL", pid]).status();
            }
        }
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for host in [Host::Offboard, Host::Robot] {
            self.kill_all_but(host, None);
        }
        let deadline = Instant::now() + Duration::from_secs(5);
        for holder in &mut self.holders {
            while holder.try_wait().ok().flatten().is_none() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        for name in &self.names {
            let _ = ip(&["netns", "del", name]);
        }
    }
}
