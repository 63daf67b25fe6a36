//! `POST /api/associate`: which pillar did each measurement see, by each method.

use std::sync::Arc;

use axum::Json;
use axum::body::Bytes;
use axum::extract::State;
use rand::SeedableRng;
use rand_distr::Distribution;
use serde::Deserialize;
use serde_json::{Value, json};

use sensor_models::core::Pose2;
use sensor_models::features::{
    AssociationMethod, AssociationOptions, FeatureModel, LandmarkParams, Measurement, associate,
};
use sensor_models::raycast::CasterKind;

use crate::App;
use crate::api::{blocking, parse, pose_on_map};
use crate::error::{ApiError, check_range};
use crate::limits;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AssociateRequest {
    pose: [f64; 3],
    #[serde(default = "default_pose_sigma")]
    pose_sigma: [f64; 2],
    params: LandmarkParams,
    #[serde(default)]
    seed: u64,
    #[serde(default = "default_landmark_range")]
    max_range: f64,
    #[serde(default = "default_gate")]
    gate_probability: f64,
}

fn default_pose_sigma() -> [f64; 2] {
    [0.3, 0.1]
}

fn default_landmark_range() -> f64 {
    8.0
}

fn default_gate() -> f64 {
    0.95
}

/// `POST /api/associate`: landmark measurements from the true `pose` (pillars in line of
/// sight within `max_range`, Table 6.4's noise), a believed pose drawn from
/// `N(pose, diag(sxy^2, sxy^2, stheta^2))` with that covariance, and each method's pairing
/// from the believed pose, with its wrong pairings and the true pairs it left out.
pub async fn associate_landmarks(
    State(app): State<Arc<App>>,
    body: Bytes,
) -> Result<Json<Value>, ApiError> {
    let r: AssociateRequest = parse(&body)?;
    blocking(move || {
        let truth = pose_on_map(&app, "pose", r.pose)?;
        let sxy = check_range("pose_sigma[0]", r.pose_sigma[0], 0.0, 5.0)?;
        let sth = check_range("pose_sigma[1]", r.pose_sigma[1], 0.0, 3.0)?;
        let max_range = check_range("max_range", r.max_range, 0.1, limits::MAX_RANGE)?;
        let gate = check_range("gate_probability", r.gate_probability, 0.5, 0.999_999)?;
        let model = FeatureModel::new(r.params, Pose2::IDENTITY)
            .map_err(|e| ApiError::bad(format!("params: {e}")))?;
        let caster = app.caster(CasterKind::Dda, max_range)?;
        let mut rng = rand::rngs::StdRng::seed_from_u64(r.seed);
        let mut seen = model.sample_visible_measurements(
            &app.landmarks,
            &truth,
            std::f64::consts::TAU,
            max_range,
            |sensor, l| {
                let d = (l.x - sensor.x).hypot(l.y - sensor.y);
                let toward =
                    Pose2::new(sensor.x, sensor.y, (l.y - sensor.y).atan2(l.x - sensor.x));
                f64::from(caster.cast(&toward)) >= d - l.signature.abs() / 2.0 - 0.1
            },
            &mut rng,
        );
        seen.truncate(limits::MEASUREMENTS);
        let unit = rand_distr::StandardNormal;
        let normal = |rng: &mut rand::rngs::StdRng| -> f64 { unit.sample(rng) };
        let believed = Pose2::new(
            truth.x + sxy * normal(&mut rng),
            truth.y + sxy * normal(&mut rng),
            sensor_models::core::wrap_angle(truth.theta + sth * normal(&mut rng)),
        );
        let cov = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(
            sxy * sxy,
            sxy * sxy,
            sth * sth,
        ));
        let z: Vec<Measurement> = seen.iter().map(|(_, m)| *m).collect();
        let mut methods = serde_json::Map::new();
        for (name, method) in [
            ("ml", AssociationMethod::MaximumLikelihood),
            ("nn", AssociationMethod::NearestNeighbor),
            ("gnn", AssociationMethod::GlobalNearestNeighbor),
            ("jcbb", AssociationMethod::Jcbb),
        ] {
            let options = AssociationOptions::default()
                .with_method(method)
                .with_gate_probability(gate)
                .with_pose_covariance(cov);
            let found = associate(&model, &app.landmarks, &believed, &z, &options);
            let wrong = found
                .correspondences
                .iter()
                .zip(&seen)
                .filter(|(c, (id, _))| c.is_some_and(|c| c != *id))
                .count();
            let left_out = found.correspondences.iter().filter(|c| c.is_none()).count();
            methods.insert(
                name.into(),
                json!({"pairs": found.correspondences, "wrong": wrong, "left_out": left_out,
                       "nodes": found.nodes}),
            );
        }
        let measurements: Vec<Value> = seen
            .iter()
            .map(|(id, m)| {
                let a = believed.theta + m.bearing;
                json!({"range": m.range, "bearing": m.bearing, "signature": m.signature,
                       "true_id": id,
                       "from_believed": [believed.x + m.range * a.cos(), believed.y + m.range * a.sin()]})
            })
            .collect();
        Ok(Json(json!({
            "truth": [truth.x, truth.y, truth.theta],
            "believed": [believed.x, believed.y, believed.theta],
            "covariance": [[sxy * sxy, 0.0, 0.0], [0.0, sxy * sxy, 0.0], [0.0, 0.0, sth * sth]],
            "measurements": measurements,
            "methods": methods,
        })))
    })
    .await
}
