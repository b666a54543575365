//! `datagen robot`: load a URDF, print a summary or forward kinematics.
//!
//! Two stages: clap [`RobotArgs`] (raw) -> [`RobotConfig`] (validated: the
//! package map, the configurations) -> output on stdout.
//!
//! Without `--fk`: a human-readable summary (links, joints, limits, geometry
//! per link). With `--fk FILE.json` (`{"q": [[q1..q7], ...]}`): one JSON object
//! `{"frames": {"<link>": [[16 numbers, row-major 4x4], ...], ...}}` with one
//! matrix per configuration, in the URDF root frame. Each `q` lists the movable
//! non-mimic joints in chain order from the root; missing trailing values
//! (such as the fingers) are 0.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context as _, bail};
use vtla::robot::{PackageMap, Robot, pose_to_row_major};

/// Arguments of `datagen robot`.
#[derive(Debug, clap::Args)]
pub struct RobotArgs {
    /// The URDF file.
    #[arg(long)]
    urdf: PathBuf,
    /// `package://NAME` -> DIR mapping (repeatable); `ROS_PACKAGE_PATH` and the
    /// URDF's folder and its parents are searched after these.
    #[arg(long = "package-path", value_name = "NAME=DIR")]
    package_path: Vec<String>,
    /// JSON file `{"q": [[...], ...]}`: print link frames for each configuration.
    #[arg(long, value_name = "FILE.json")]
    fk: Option<PathBuf>,
    /// Links to print with `--fk` (repeatable; default: all).
    #[arg(long = "link", value_name = "NAME")]
    links: Vec<String>,
}

#[derive(serde::Deserialize)]
struct FkFile {
    q: Vec<Vec<f64>>,
}

/// Validated `datagen robot` configuration.
struct RobotConfig {
    robot: Robot,
    fk: Option<(Vec<Vec<f64>>, Vec<String>)>,
}

impl RobotConfig {
    fn from_args(a: RobotArgs) -> anyhow::Result<Self> {
        let mut packages = PackageMap::new();
        for spec in &a.package_path {
            packages = packages.with_mapping(spec)?;
        }
        let packages = packages.use_ros_package_path();
        let robot = Robot::from_urdf_file(&a.urdf, &packages).context("cannot load the robot")?;
        let fk = match a.fk {
            None => {
                if !a.links.is_empty() {
                    bail!("--link needs --fk");
                }
                None
            }
            Some(path) => {
                let text = std::fs::read_to_string(&path)
                    .with_context(|| format!("cannot read {}", path.display()))?;
                let file: FkFile = serde_json::from_str(&text).with_context(|| {
                    format!("expected {{\"q\": [[...], ...]}} in {}", path.display())
                })?;
                let links = if a.links.is_empty() {
                    robot.links.iter().map(|l| l.name.clone()).collect()
                } else {
                    a.links
                };
                for l in &links {
                    robot.link_index(l)?;
                }
                Some((file.q, links))
            }
        };
        Ok(Self { robot, fk })
    }
}

/// Runs `datagen robot`.
pub fn run(args: RobotArgs) -> anyhow::Result<()> {
    let cfg = RobotConfig::from_args(args)?;
    let mut out = std::io::stdout().lock();
    let Some((qs, links)) = cfg.fk else {
        write!(out, "{}", cfg.robot.summary())?;
        return Ok(());
    };
    let chain = cfg.robot.chain();
    let padded = qs
        .iter()
        .enumerate()
        .map(|(i, q)| {
            if q.len() > chain.dof() {
                bail!(
                    "configuration {i} has {} values; the robot has {} ({:?})",
                    q.len(),
                    chain.dof(),
                    chain.dof_names()
                );
            }
            let mut v = q.clone();
            v.resize(chain.dof(), 0.0);
            Ok(v)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let frames = chain.fk_batch(&padded)?;
    let mut by_link: BTreeMap<&str, Vec<Vec<f64>>> = BTreeMap::new();
    for name in &links {
        let i = chain.link_index(name)?;
        by_link.insert(
            name,
            frames
                .iter()
                .map(|f| pose_to_row_major(&f[i]).to_vec())
                .collect(),
        );
    }
    serde_json::to_writer(&mut out, &serde_json::json!({ "frames": by_link }))?;
    writeln!(out)?;
    Ok(())
}
