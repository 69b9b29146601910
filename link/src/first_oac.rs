//! `spoac bench link --goals N`: how long from a goal to the plan's first OAC
//! started, with the planner on the other host (`launch/robot.toml` and
//! `launch/offboard.toml` on the two hosts of [`crate::netns`]) against the
//! whole group on one (`launch/default.toml` on the robot's host), in one run.
//!
//! Each arrangement first makes the drink (`spoac goal --cup cup1 --juice
//! applejuice --wait`): the robot explores before it knows where cup1 is, so
//! that figure is mostly the search, and varies by seconds. It is reported on
//! its own. Then, with the kitchen known, `N` goals move cup1 to the Stove and
//! back to the Sideboard in turn (`spoac goal --formula … --wait`): each needs a
//! plan of a few OACs and no exploration, so goal → first OAC is the goal's way
//! to the planner, the search, and the first command's way back to the
//! executive. Every goal must be achieved in the simulated world. Times are
//! `spoac goal`'s own ("the first OAC of the plan started N ms after the goal
//! was sent"), taken on the robot's clock.

use std::path::Path;
use std::time::Duration;

use crate::netns::{Host, Hosts};
use crate::split::{HostGroup, launch_file, text};

/// The goals of the rounds, in turn: cup1 to the Stove, and back.
pub const ROUND_GOALS: [&str; 2] = ["K(objLocation(cup1, Stove))", "K(objLocation(cup1, Sideboard))"];
/// How long one arrangement's group may take to come up.
const UP_GUARD: Duration = Duration::from_secs(120);
/// How long one goal may take (`spoac goal --timeout-s`).
const GOAL_TIMEOUT_S: &str = "300";

/// One arrangement's figures, ms.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Arrangement {
    /// The first goal (make-drink, with the search for cup1).
    pub first_goal_ms: f64,
    /// Each round's goal → first OAC, in order.
    pub rounds_ms: Vec<f64>,
}

impl Arrangement {
    /// The rounds' median, ms.
    pub fn median_ms(&self) -> f64 {
        percentile(&self.rounds_ms, 0.5)
    }
}

/// Both arrangements, measured in one run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FirstOacBench {
    /// The planner on the other host.
    pub remote: Arrangement,
    /// The whole group on the robot's host.
    pub local: Arrangement,
}

/// The `q` quantile of `values` (nearest rank, as the snapshot rows); NaN when there are none.
fn percentile(values: &[f64], q: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    crate::bench::nearest_rank(&sorted, q).unwrap_or(f64::NAN)
}

/// The time `spoac goal --wait` printed for the plan's first OAC, ms.
pub fn first_oac_ms(said: &str) -> Option<f64> {
    let line = said.lines().find(|l| l.starts_with("the first OAC of the plan started "))?;
    line.strip_prefix("the first OAC of the plan started ")?.split(" ms ").next()?.parse().ok()
}

/// `spoac goal ARGS --wait` on the robot's host: goal → first OAC, ms, once the
/// goal holds in the simulated world.
fn goal(hosts: &Hosts, spoac: &Path, robot: &HostGroup, group: &str, args: &[&str]) -> Result<f64, String> {
    let mut all = vec!["goal", "--group", group];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--wait", "--timeout-s", GOAL_TIMEOUT_S]);
    let output = robot.spoac(hosts, spoac, &all)?;
    let said = text(&output);
    if !output.status.success() || !said.contains("achieved in the simulated world") {
        return Err(format!("spoac {}: the goal was not achieved:\n{said}", all.join(" ")));
    }
    first_oac_ms(&said).ok_or_else(|| format!("spoac {}: no first OAC's time in:\n{said}", all.join(" ")))
}

/// The first goal and `rounds` goals of one arrangement, whose robot's half is `robot`.
fn arrangement(
    hosts: &Hosts,
    spoac: &Path,
    robot: &HostGroup,
    group: &str,
    rounds: u32,
) -> Result<Arrangement, String> {
    let first_goal_ms = goal(hosts, spoac, robot, group, &["--cup", "cup1", "--juice", "applejuice"])?;
    let mut rounds_ms = Vec::with_capacity(rounds as usize);
    for round in 0..rounds as usize {
        rounds_ms.push(goal(hosts, spoac, robot, group, &["--formula", ROUND_GOALS[round % ROUND_GOALS.len()]])?);
    }
    Ok(Arrangement { first_goal_ms, rounds_ms })
}

/// Runs both arrangements with `rounds` goals each; `spoac` is the binary,
/// `shipped` the repository's `launch/`.
pub fn run(spoac: &Path, shipped: &Path, rounds: u32) -> Result<FirstOacBench, String> {
    let hosts = Hosts::make(&format!("g{}", std::process::id() % 10_000))?;
    let dir = std::env::temp_dir().join(format!("spoac-bench-first-oac-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let result = (|| {
        let group = format!("bfr{}", std::process::id());
        let robot_launch = launch_file(shipped, &dir, "robot.toml", &group, "")?;
        let offboard_launch = launch_file(shipped, &dir, "offboard.toml", &group, "")?;
        let robot = HostGroup::up(&hosts, Host::Robot, spoac, &robot_launch, &dir.join("robot"), UP_GUARD)?;
        let offboard = HostGroup::up(&hosts, Host::Offboard, spoac, &offboard_launch, &dir.join("offboard"), UP_GUARD)?;
        let remote = arrangement(&hosts, spoac, &robot, &group, rounds);
        offboard.down(&hosts, spoac, &group)?;
        robot.down(&hosts, spoac, &group)?;
        let remote = remote?;

        let group = format!("bfl{}", std::process::id());
        let local_launch = launch_file(shipped, &dir, "default.toml", &group, "")?;
        let local = HostGroup::up(&hosts, Host::Robot, spoac, &local_launch, &dir.join("local"), UP_GUARD)?;
        let measured = arrangement(&hosts, spoac, &local, &group, rounds);
        local.down(&hosts, spoac, &group)?;
        Ok(FirstOacBench { remote, local: measured? })
    })();
    drop(hosts);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

impl core::fmt::Display for FirstOacBench {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let rounds = self.remote.rounds_ms.len();
        writeln!(
            f,
            "goal → the plan's first OAC started (ms, on the robot's clock): {rounds} goals per arrangement, cup1 to the Stove and back, the kitchen known"
        )?;
        writeln!(f, "{:<32} {:>9} {:>9} {:>9} {:>14}", "arrangement", "p50", "min", "max", "first goal*")?;
        for (name, a) in [("planner on the other host", &self.remote), ("whole group on one host", &self.local)] {
            writeln!(
                f,
                "{name:<32} {:>9.1} {:>9.1} {:>9.1} {:>14.1}",
                a.median_ms(),
                percentile(&a.rounds_ms, 0.0),
                percentile(&a.rounds_ms, 1.0),
                a.first_goal_ms
            )?;
        }
        let ratio = self.remote.median_ms() / self.local.median_ms();
        writeln!(f, "remote ÷ local: p50 {ratio:.2}× (+{:.1} ms)", self.remote.median_ms() - self.local.median_ms())?;
        write!(f, "* make-drink from the start: the robot searches for cup1 first, so this is mostly the search")
    }
}

#[cfg(test)]
mod tests {
    use super::{first_oac_ms, percentile};

    #[test]
    fn the_first_oacs_time_is_read_from_what_spoac_goal_says() {
        let said = "goal sent to group g: K(objLocation(cup1, Stove))\n\
                    the first OAC of the plan started 412.5 ms after the goal was sent: grasp(cup1, Sideboard, leftHand)#7\n\
                    achieved in the simulated world";
        assert_eq!(first_oac_ms(said), Some(412.5));
        assert_eq!(first_oac_ms("achieved in the simulated world"), None);
        assert_eq!(first_oac_ms("the first OAC of the plan started soon ms after"), None);
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let values = [5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(percentile(&values, 0.5), 3.0);
        assert_eq!(percentile(&values, 0.0), 1.0);
        assert_eq!(percentile(&values, 1.0), 5.0);
        assert!(percentile(&[], 0.5).is_nan());
    }
}
