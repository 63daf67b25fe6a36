//! `localize`'s settings from its flags: the initial belief, annealing, the refinement, the
//! likelihood exponent, the motion model and the odometry noise, over a nav2 file's.

use std::path::Path;

use sensor_models::localization::motion_learn::MotionFit;
use sensor_models::localization::nav2::Nav2Amcl;
use sensor_models::localization::replay::OdometryNoise;
use sensor_models::localization::{
    FilterConfig, FreeSpace, GLOBAL_ANNEAL_ESS, MotionTail, OdometryMotionModel, ParticleFilter,
    Refinement, Relocalization,
};
use sensor_models::maps::Pose2;

use crate::args;
use crate::commands::localize::LocalizeArgs;
use crate::error::CliError;

fn numbers(flag: &str, text: &str, n: usize) -> Result<Vec<f64>, CliError> {
    args::finite_numbers(text, Some(n)).map_err(|message| CliError::Argument {
        flag: flag.into(),
        message,
    })
}

pub(super) enum Init {
    Gaussian(Pose2, f64, f64),
    Truth,
    Global,
}

/// `--anneal`: `auto` anneals a global start to 5%, `off` never, a share in (0, 1) any start.
fn parse_anneal(text: &str, global: bool) -> Result<Option<f64>, CliError> {
    match text {
        "auto" => Ok(global.then_some(GLOBAL_ANNEAL_ESS)),
        "off" => Ok(None),
        _ => match text.parse::<f64>() {
            Ok(t) if t > 0.0 && t < 1.0 => Ok(Some(t)),
            _ => Err(CliError::Argument {
                flag: "--anneal".into(),
                message: format!("{text:?}: expected auto, off or a share in (0, 1)"),
            }),
        },
    }
}

/// `--anneal-end`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum AnnealEnd {
    /// At the first update that needs no tempering.
    Untempered,
    /// Also once the cloud has converged (nav2's test).
    Converged,
}

/// `--refine SHARE[,CENTRES[,SPREAD]]`; the ranges are the filter's to check.
fn parse_refine(text: &str) -> Result<Refinement, CliError> {
    let v = args::finite_numbers(text, None).map_err(|message| CliError::Argument {
        flag: "--refine".into(),
        message,
    })?;
    let d = Refinement::default();
    let centres = v.get(1).copied().unwrap_or(d.centres as f64);
    if v.is_empty() || v.len() > 3 || !((1.0..=1e6).contains(&centres) && centres.fract() == 0.0) {
        return Err(CliError::Argument {
            flag: "--refine".into(),
            message: format!("`{text}`: SHARE[,CENTRES[,SPREAD]], CENTRES a whole number from 1"),
        });
    }
    Ok(Refinement {
        share: v[0],
        centres: centres as usize,
        spread: v.get(2).copied().unwrap_or(d.spread),
    })
}

pub(super) fn parse_init(text: &str) -> Result<Init, CliError> {
    match text {
        "truth" => Ok(Init::Truth),
        "global" => Ok(Init::Global),
        _ => {
            let v = args::finite_numbers(text, None).map_err(|message| CliError::Argument {
                flag: "--init".into(),
                message,
            })?;
            match v.as_slice() {
                [x, y, t] => Ok(Init::Gaussian(Pose2::new(*x, *y, *t), 0.5, 0.26)),
                [x, y, t, sxy, st] if *sxy >= 0.0 && *st >= 0.0 => {
                    Ok(Init::Gaussian(Pose2::new(*x, *y, *t), *sxy, *st))
                }
                _ => Err(CliError::Argument {
                    flag: "--init".into(),
                    message: format!(
                        "`{text}` is not truth, global, x,y,theta or x,y,theta,sxy,stheta (standard deviations >= 0)"
                    ),
                }),
            }
        }
    }
}

/// `--likelihood-exponent`: a number, or a file with `{"likelihood_exponent": E, ...}` (what
/// `likelihood-exponent --json` prints). Its range is the filter's to check.
fn likelihood_exponent_of(text: &str) -> Result<f64, CliError> {
    if let Ok(v) = args::finite(text) {
        return Ok(v);
    }
    let path = Path::new(text);
    let body = std::fs::read_to_string(path).map_err(|source| CliError::Io {
        path: path.into(),
        source,
    })?;
    let value: serde_json::Value = serde_json::from_str(&body).map_err(|e| CliError::Json {
        path: path.into(),
        message: e.to_string(),
    })?;
    value["likelihood_exponent"]
        .as_f64()
        .ok_or_else(|| CliError::Json {
            path: path.into(),
            message: "no number `likelihood_exponent` (write it with `sensor-models likelihood-exponent --json`)".into(),
        })
}

/// Four alphas as a motion model of `kind`'s kind, checked (`flag` names it in errors).
fn alphas_model(
    flag: &str,
    a: &[f64],
    base: OdometryMotionModel,
) -> Result<OdometryMotionModel, CliError> {
    let m = OdometryMotionModel {
        alpha1: a[0],
        alpha2: a[1],
        alpha3: a[2],
        alpha4: a[3],
        ..base
    };
    m.validate().map_err(|source| CliError::Invalid {
        context: flag.into(),
        source,
    })?;
    Ok(m)
}

/// A learned motion model: the alphas, and the odometry's (translation, rotation) scale.
pub(super) type MotionParams = (OdometryMotionModel, (f64, f64));

/// `--motion-params`: the learned alphas and scale, when given.
pub(super) fn motion_params_of(args: &LocalizeArgs) -> Result<Option<MotionParams>, CliError> {
    let Some(path) = &args.motion_params else {
        return Ok(None);
    };
    let body = std::fs::read_to_string(path).map_err(|e| CliError::io(path, e))?;
    let value: serde_json::Value = serde_json::from_str(&body).map_err(|e| CliError::Json {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let parsed = MotionFit::from_json(&value).map_err(|e| CliError::Argument {
        flag: path.display().to_string(),
        message: crate::error::one_line(&e),
    })?;
    Ok(Some(parsed))
}

/// `--odometry-noise` and `--odometry-drift`.
pub(super) fn odometry_noise_of(args: &LocalizeArgs) -> Result<OdometryNoise, CliError> {
    noise_from_text(&args.odometry_noise, &args.odometry_drift)
}

/// The noise of derived odometry from the texts of `--odometry-noise` (four alphas) and
/// `--odometry-drift` (two positive scales).
pub(super) fn noise_from_text(noise: &str, drift: &str) -> Result<OdometryNoise, CliError> {
    let n = numbers("--odometry-noise", noise, 4)?;
    let d = numbers("--odometry-drift", drift, 2)?;
    let noise = alphas_model("--odometry-noise", &n, OdometryMotionModel::default())?;
    if !(d[0] > 0.0 && d[1] > 0.0) {
        return Err(CliError::Argument {
            flag: "--odometry-drift".into(),
            message: format!("scales must be positive, got {},{}", d[0], d[1]),
        });
    }
    Ok(OdometryNoise {
        noise,
        drift: (d[0], d[1]),
    })
}

/// `--motion-tail`: `SHARE,SCALE`, `off`, or by default the library's tail (none for nav2's
/// filter, and for a global start, whose cloud covers the map already).
fn motion_tail_of(args: &LocalizeArgs, global: bool) -> Result<Option<MotionTail>, CliError> {
    match args.motion_tail.as_deref() {
        Some("off") => Ok(None),
        Some(text) => {
            let v = numbers("--motion-tail", text, 2)?;
            Ok(Some(MotionTail {
                share: v[0],
                scale: v[1],
            }))
        }
        None => Ok((!(args.nav2_preset() || global)).then(MotionTail::default)),
    }
}

/// `--relocalize`: on unless asked off, or the filter is nav2's; `--kidnap-prior` only with it
/// on, and in (0, 1].
fn relocalize_of(args: &LocalizeArgs) -> Result<Option<Relocalization>, CliError> {
    let on = match args.relocalize {
        Some(s) => s == Switch::On,
        None => !args.nav2_preset(),
    };
    if !on {
        return match args.kidnap_prior {
            Some(_) => Err(CliError::Argument {
                flag: "--kidnap-prior".into(),
                message: "relocalization is off (--relocalize off, --nav2 or --nav2-params): \
                          --relocalize on to use it"
                    .into(),
            }),
            None => Ok(None),
        };
    }
    let d = Relocalization::default();
    let r = d.with_kidnap_prior(args.kidnap_prior.unwrap_or(d.kidnap_prior));
    r.validate().map_err(|source| CliError::Invalid {
        context: "--kidnap-prior".into(),
        source,
    })?;
    Ok(Some(r))
}

/// The filter's settings from the nav2 file (if any) and the flags over it.
pub(super) fn filter_config(
    args: &LocalizeArgs,
    nav2: Option<&Nav2Amcl>,
    global: bool,
) -> Result<(FilterConfig, f64), CliError> {
    let nav2_motion = nav2.map(|n| n.filter.motion);
    let base = nav2_motion.unwrap_or_default();
    let motion = match (&args.alphas, motion_params_of(args)?) {
        (Some(text), _) => alphas_model("--alphas", &numbers("--alphas", text, 4)?, base)?,
        (None, Some((learned, _))) => OdometryMotionModel {
            kind: base.kind,
            alpha5: base.alpha5,
            ..learned
        },
        (None, None) => base,
    };
    let exponent = likelihood_exponent_of(&args.likelihood_exponent)?;
    let mut config = nav2
        .map_or_else(FilterConfig::default, |n| n.filter)
        .with_motion(motion)
        .with_refine(args.refine.as_deref().map(parse_refine).transpose()?)
        .with_likelihood_exponent(exponent)
        .with_anneal_ess(parse_anneal(&args.anneal, global)?)
        .with_anneal_until_converged(args.anneal_end == AnnealEnd::Converged)
        .with_motion_tail(motion_tail_of(args, global)?)
        .with_relocalize(relocalize_of(args)?);
    if let Some(p) = args.particles {
        config = config.with_particles(p.get());
    }
    if let Some(k) = &args.kld {
        let v = numbers("--kld", k, 2)?;
        if !(v[0] >= 1.0
            && v[1] >= v[0]
            && v[1] <= 1e7
            && v[0].fract() == 0.0
            && v[1].fract() == 0.0)
        {
            return Err(CliError::Argument {
                flag: "--kld".into(),
                message: format!(
                    "`{k}` is not MIN,MAX with 1 <= MIN <= MAX <= 1e7 (whole numbers)"
                ),
            });
        }
        config = config
            .with_min_particles(v[0] as usize)
            .with_max_particles(v[1] as usize);
    }
    config.validate().map_err(|source| CliError::Invalid {
        context: "filter".into(),
        source,
    })?;
    Ok((config, exponent))
}

/// An `on` / `off` flag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum Switch {
    /// On.
    On,
    /// Off.
    Off,
}

/// `--motion-noise`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum MotionNoise {
    /// Learned from the log without its corrected poses.
    Learn,
}

/// The filter at the start of a run: `init`'s belief with `config`.
pub(super) fn initial_filter(
    init: &Init,
    config: FilterConfig,
    first: Pose2,
    free: &FreeSpace,
    seed: u64,
) -> Result<ParticleFilter, CliError> {
    let diagonal = |sxy: f64, st: f64| {
        [
            [sxy * sxy, 0.0, 0.0],
            [0.0, sxy * sxy, 0.0],
            [0.0, 0.0, st * st],
        ]
    };
    match init {
        // nav2's initial_cov: 0.25 m^2 in x and y, 0.068 rad^2.
        Init::Truth => ParticleFilter::gaussian(
            config,
            first,
            [[0.25, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, 0.068]],
            seed,
        ),
        Init::Gaussian(p, sxy, st) => {
            ParticleFilter::gaussian(config, *p, diagonal(*sxy, *st), seed)
        }
        Init::Global => ParticleFilter::uniform(config, free.clone(), seed),
    }
    .map_err(|source| CliError::Invalid {
        context: "--init".into(),
        source,
    })
}
