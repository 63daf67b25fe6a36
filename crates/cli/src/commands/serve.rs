//! `sensor-models serve`: the interactive simulation in a browser (crates/serve).

use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener};
use std::path::PathBuf;

use sensor_models::maps::{LandmarkMap, LoadOptions, load_map};
use sensor_models_serve::{App, ctrl_c, serve};

use crate::commands::shared::{BagArgs, LogRef, ScanSubset, log_records_noted};
use crate::error::CliError;

/// `serve [--map MAP] [--carmen LOG | --bag BAG] [--landmarks LM] [--port P] [--bind ADDR] [--open]`.
#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// A map (ROS map YAML or map JSON) instead of the built-in office; the localization panel
    /// needs the office.
    #[arg(long)]
    map: Option<PathBuf>,
    /// A CARMEN log with corrected poses on --map, for the player: the filter runs over it,
    /// and the page draws the cloud, the truth, the estimate and the reliability, and can
    /// kidnap the robot. Without it the player plays simulated laps of the built-in office.
    #[arg(long, requires = "map", conflicts_with = "bag")]
    carmen: Option<PathBuf>,
    /// A ROS 2 bag with its ground truth (--truth-topic or --truth) on --map, for the player,
    /// as --carmen.
    #[arg(long, requires = "map")]
    bag: Option<PathBuf>,
    /// How to read the bag.
    #[command(flatten)]
    bag_args: BagArgs,
    /// Landmarks (`{"landmarks": [...]}` JSON); default the office's pillars, none with --map.
    #[arg(long)]
    landmarks: Option<PathBuf>,
    /// The port (0: any free one).
    #[arg(long, default_value_t = 8017)]
    port: u16,
    /// The address to listen on: loopback unless told otherwise (e.g. 0.0.0.0 for every
    /// interface: the API has no authentication).
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    bind: IpAddr,
    /// Open the page in the default browser (xdg-open / open).
    #[arg(long)]
    open: bool,
}

/// Runs the server until Ctrl-C.
pub fn run(a: &ServeArgs) -> Result<(), CliError> {
    let grid = match &a.map {
        Some(path) => Some(load_map(path, LoadOptions::default())?),
        None => None,
    };
    let landmarks = match &a.landmarks {
        Some(path) => Some(LandmarkMap::read(path)?),
        None => None,
    };
    let mut app = match (grid, landmarks) {
        (None, None) => App::office(),
        (None, Some(l)) => App::new(sensor_models::maps::office().grid, l),
        (Some(g), l) => App::new(g, l.unwrap_or_default()),
    };
    let log = match (&a.carmen, &a.bag) {
        (Some(path), _) => {
            a.bag_args.refuse_without_bag()?;
            Some((path, LogRef::Carmen(path), "--carmen"))
        }
        (None, Some(path)) => Some((path, LogRef::Bag(path, a.bag_args.options()), "--bag")),
        (None, None) => {
            a.bag_args.refuse_without_bag()?;
            None
        }
    };
    if let Some((path, log, flag)) = log {
        let (records, _, notes) = log_records_noted(&log, None, ScanSubset::All)?;
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into(),
        );
        app = app
            .with_log(&name, records)
            .map_err(|e| CliError::Argument {
                flag: flag.into(),
                message: e.to_string(),
            })?;
        for note in notes {
            eprintln!("{note}");
        }
    }
    let addr = SocketAddr::new(a.bind, a.port);
    let listener = TcpListener::bind(addr).map_err(|e| CliError::Argument {
        flag: "--port".into(),
        message: format!("cannot listen on {addr}: {e}"),
    })?;
    let local = listener.local_addr().map_err(|e| CliError::Argument {
        flag: "--port".into(),
        message: e.to_string(),
    })?;
    let url = format!("http://{local}/");
    eprintln!("sensor-models: serving {url} (Ctrl-C stops)");
    if a.open {
        open_browser(&url);
    }
    serve(app, listener, ctrl_c()).map_err(|e| CliError::Argument {
        flag: "--port".into(),
        message: format!("the server stopped: {e}"),
    })?;
    eprintln!("sensor-models: stopped");
    Ok(())
}

/// Best effort: a browser that cannot be started is a warning, not a failure.
fn open_browser(url: &str) {
    let opener = if cfg!(target_os = "macos") {
        "open"
    } else {
        "xdg-open"
    };
    if let Err(e) = std::process::Command::new(opener)
        .arg(url)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
    {
        eprintln!("sensor-models: warning: could not open a browser ({opener}: {e}); open {url}");
    }
}
