//! The board's HTTP(S) server (axum): the two pages and their assets, embedded in the binary
//! (no CDN: a site without internet works), the JSON API the pages read, the live updates as
//! server-sent events, the commands, and the MCAP download. Every request passes the
//! authentication of [`super::auth`]; every parameter is checked before it is used.

use std::collections::BTreeMap;
use std::convert::Infallible;
use std::net::SocketAddr;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use axum::body::Bytes;
use axum::extract::{Path, Query, Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Extension, Json, Router};
use serde::Deserialize;
use serde_json::{json, Value};

use super::auth::Principal;
use super::command::{to_command, CommandRequest};
use super::error::BoardError;
use super::feed::{wall_ns, Shared};
use super::state::{AlarmRow, AssetBoard, BoardState};
use crate::stream::keys;
use crate::stream::messages::DiagnosisMessage;

/// How often the live updates look for changes.
pub const LIVE_TICK: Duration = Duration::from_millis(500);
/// The longest download (min).
pub const MAX_DOWNLOAD_MINUTES: u64 = 120;

#[derive(rust_embed::Embed)]
#[folder = "src/board/web/"]
struct Web;

type Ctx = Arc<Shared>;

/// The routes of the board over `shared`.
pub fn router(shared: Ctx) -> Router {
    Router::new()
        .route("/", get(|| page("index.html")))
        .route(
            "/asset/{name}",
            get(|Path(_name): Path<String>| page("asset.html")),
        )
        .route("/static/{*path}", get(static_file))
        .route("/api/me", get(me))
        .route("/api/fleet", get(fleet))
        .route("/api/assets/{name}", get(asset))
        .route("/api/assets/{name}/recording.mcap", get(download))
        .route("/api/events", get(events))
        .route("/api/command", post(command))
        .layer(middleware::from_fn_with_state(shared.clone(), authenticate))
        .layer(middleware::from_fn(security_headers))
        .with_state(shared)
}

/// Binds `addr` and serves the board on the current runtime (HTTPS with the config's TLS
/// files); returns the bound address.
pub async fn serve(shared: Ctx, addr: SocketAddr) -> Result<SocketAddr, BoardError> {
    let app = router(shared.clone());
    match shared.config.tls.clone() {
        None => {
            let listener = tokio::net::TcpListener::bind(addr)
                .await
                .map_err(|e| BoardError::start(format!("HTTP on {addr}"), e))?;
            let bound = listener
                .local_addr()
                .map_err(|e| BoardError::start(format!("HTTP on {addr}"), e))?;
            tokio::spawn(async move {
                if let Err(e) = axum::serve(listener, app).await {
                    tracing::error!("board: HTTP server stopped: {e}");
                }
            });
            Ok(bound)
        }
        Some(tls) => {
            install_ring_provider();
            let config = axum_server::tls_rustls::RustlsConfig::from_pem_file(
                &tls.certificate,
                &tls.private_key,
            )
            .await
            .map_err(|e| {
                BoardError::start(
                    format!(
                        "TLS files {} / {}",
                        tls.certificate.display(),
                        tls.private_key.display()
                    ),
                    e,
                )
            })?;
            let handle = axum_server::Handle::new();
            let server = axum_server::bind_rustls(addr, config).handle(handle.clone());
            tokio::spawn(async move {
                if let Err(e) = server.serve(app.into_make_service()).await {
                    tracing::error!("board: HTTPS server stopped: {e}");
                }
            });
            handle
                .listening()
                .await
                .ok_or_else(|| BoardError::start(format!("HTTPS on {addr}"), "did not bind"))
        }
    }
}

/// Installs ring as the process' rustls provider: the one zenoh's TLS transport already builds
/// (aws-lc-rs, rustls' post-quantum default, would add a C build with cmake). Deprecated in
/// rustls 0.23.48 only for its lack of post-quantum key exchange. A second install is a no-op.
#[allow(deprecated)]
fn install_ring_provider() {
    let _ = rustls::crypto::ring::default_provider().install_default();
}

async fn authenticate(State(s): State<Ctx>, mut req: Request, next: Next) -> Response {
    let header = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok());
    match s.config.authenticate(header) {
        Ok(who) => {
            req.extensions_mut().insert(who);
            next.run(req).await
        }
        Err(e) => (
            StatusCode::UNAUTHORIZED,
            [(header::WWW_AUTHENTICATE, "Basic realm=\"geartwin board\"")],
            e.to_string(),
        )
            .into_response(),
    }
}

async fn security_headers(req: Request, next: Next) -> Response {
    let mut r = next.run(req).await;
    let h = r.headers_mut();
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; frame-ancestors 'none'",
        ),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    r
}

fn error(status: StatusCode, message: impl Into<String>) -> Response {
    (status, Json(json!({ "error": message.into() }))).into_response()
}

async fn page(name: &'static str) -> Response {
    embedded(name)
}

async fn static_file(Path(path): Path<String>) -> Response {
    embedded(&path)
}

fn embedded(path: &str) -> Response {
    let Some(file) = Web::get(path) else {
        return error(StatusCode::NOT_FOUND, format!("no file `{path}`"));
    };
    let mime = match path.rsplit('.').next() {
        Some("html") => "text/html; charset=utf-8",
        Some("js") => "text/javascript; charset=utf-8",
        Some("css") => "text/css; charset=utf-8",
        Some("svg") => "image/svg+xml",
        Some("png") => "image/png",
        _ => "application/octet-stream",
    };
    ([(header::CONTENT_TYPE, mime)], file.data.into_owned()).into_response()
}

async fn me(Extension(who): Extension<Principal>) -> Response {
    Json(json!({ "name": who.name, "role": who.role })).into_response()
}

async fn fleet(State(s): State<Ctx>, Extension(who): Extension<Principal>) -> Response {
    Json(fleet_json(&s, &who)).into_response()
}

async fn asset(
    State(s): State<Ctx>,
    Extension(who): Extension<Principal>,
    Path(name): Path<String>,
) -> Response {
    if !keys::is_valid_asset(&name) {
        return error(
            StatusCode::BAD_REQUEST,
            format!("`{name}` is not an asset id"),
        );
    }
    let state = s.state();
    match state.asset(&name) {
        Some(a) => Json(asset_json(&state, a, &who, true)).into_response(),
        None => error(StatusCode::NOT_FOUND, format!("no asset `{name}` seen")),
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DownloadQuery {
    minutes: Option<u64>,
}

async fn download(
    State(s): State<Ctx>,
    Path(name): Path<String>,
    query: Result<Query<DownloadQuery>, axum::extract::rejection::QueryRejection>,
) -> Response {
    let Ok(Query(q)) = query else {
        return error(StatusCode::BAD_REQUEST, "the only parameter is `minutes`");
    };
    let minutes = q.minutes.unwrap_or(10);
    if !(1..=MAX_DOWNLOAD_MINUTES).contains(&minutes) {
        return error(
            StatusCode::BAD_REQUEST,
            format!("`minutes` {minutes}: between 1 and {MAX_DOWNLOAD_MINUTES}"),
        );
    }
    if !keys::is_valid_asset(&name) {
        return error(
            StatusCode::BAD_REQUEST,
            format!("`{name}` is not an asset id"),
        );
    }
    let Some(asset) = s.state().asset(&name).cloned() else {
        return error(StatusCode::NOT_FOUND, format!("no asset `{name}` seen"));
    };
    let bytes = tokio::task::spawn_blocking(move || {
        super::export::recent_as_mcap(&asset, minutes, wall_ns())
    })
    .await;
    match bytes {
        Ok(Ok(bytes)) => (
            [
                (header::CONTENT_TYPE, "application/octet-stream".to_string()),
                (
                    header::CONTENT_DISPOSITION,
                    format!("attachment; filename=\"{name}-last-{minutes}min.mcap\""),
                ),
            ],
            bytes,
        )
            .into_response(),
        Ok(Err(e)) => error(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

async fn command(
    State(s): State<Ctx>,
    Extension(who): Extension<Principal>,
    body: Bytes,
) -> Response {
    let refuse = |status: StatusCode, why: String| {
        s.counters.commands_refused.fetch_add(1, Ordering::Relaxed);
        tracing::warn!(user = ?who.name, "board: command refused: {why}");
        error(status, why)
    };
    let request: CommandRequest = match serde_json::from_slice(&body) {
        Ok(r) => r,
        Err(e) => return refuse(StatusCode::BAD_REQUEST, format!("not a command: {e}")),
    };
    let max_shelve_s = s.state().limits().max_shelve_s;
    let command = match to_command(&request, &who, max_shelve_s) {
        Ok(c) => c,
        Err(e @ super::command::CommandError::Forbidden { .. }) => {
            return refuse(StatusCode::FORBIDDEN, e.to_string())
        }
        Err(e) => return refuse(StatusCode::UNPROCESSABLE_ENTITY, e.to_string()),
    };
    match s.send_command(&command) {
        Ok(()) => (StatusCode::ACCEPTED, Json(json!({ "sent": command }))).into_response(),
        Err(why) => refuse(StatusCode::BAD_GATEWAY, why),
    }
}

#[derive(Debug, Deserialize)]
struct EventsQuery {
    asset: Option<String>,
}

/// What a live-update stream has sent so far.
struct Sent {
    fleet_version: u64,
    asset_version: u64,
    view_window: Option<u64>,
    first: bool,
}

async fn events(
    State(s): State<Ctx>,
    Extension(who): Extension<Principal>,
    Query(q): Query<EventsQuery>,
) -> Response {
    let asset = q.asset.filter(|a| keys::is_valid_asset(a));
    let start = Sent {
        fleet_version: u64::MAX,
        asset_version: u64::MAX,
        view_window: None,
        first: true,
    };
    let stream = futures_util::stream::unfold(start, move |mut sent| {
        let (s, who, asset) = (s.clone(), who.clone(), asset.clone());
        async move {
            loop {
                if !sent.first {
                    tokio::time::sleep(LIVE_TICK).await;
                }
                sent.first = false;
                if let Some(data) = live_update(&s, &who, asset.as_deref(), &mut sent) {
                    let event = Event::default().event("update").data(data.to_string());
                    return Some((Ok::<Event, Infallible>(event), sent));
                }
            }
        }
    });
    Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response()
}

/// The update to send, if anything changed: the fleet, and the asset (with its view only when
/// a new window was drawn, as the view is the large part).
fn live_update(s: &Shared, who: &Principal, asset: Option<&str>, sent: &mut Sent) -> Option<Value> {
    let state = s.state();
    let board = asset.and_then(|name| state.asset(name));
    let fleet_changed = state.version() != sent.fleet_version;
    let asset_changed = board.is_some_and(|a| a.version != sent.asset_version);
    if !fleet_changed && !asset_changed {
        return None;
    }
    sent.fleet_version = state.version();
    let mut update = json!({ "fleet": fleet_json_of(&state, s, who) });
    if let Some(a) = board.filter(|_| asset_changed) {
        sent.asset_version = a.version;
        let window = a.view.as_ref().map(|v| v.window_index);
        let with_view = window != sent.view_window;
        sent.view_window = window;
        update["asset"] = asset_json(&state, a, who, with_view);
    }
    Some(update)
}

fn fleet_json(s: &Shared, who: &Principal) -> Value {
    let state = s.state();
    fleet_json_of(&state, s, who)
}

fn fleet_json_of(state: &BoardState, s: &Shared, who: &Principal) -> Value {
    let assets: Vec<Value> = state.by_urgency().into_iter().map(tile).collect();
    let mut alarms: Vec<&AlarmRow> = state
        .assets()
        .values()
        .flat_map(|a| a.alarms.values())
        .filter(|r| r.state != crate::alarm::AlarmState::Normal)
        .collect();
    // Waiting for an operator first, then danger before alert, then the newest.
    alarms.sort_by(|a, b| {
        b.needs_acknowledgement
            .cmp(&a.needs_acknowledgement)
            .then(b.level.cmp(&a.level))
            .then(b.since_wall_ns.cmp(&a.since_wall_ns))
    });
    json!({
        "prefix": s.prefix,
        "now_ns": wall_ns(),
        "max_shelve_s": state.limits().max_shelve_s,
        "limits": limits_json(state.limits()),
        "me": { "name": who.name, "role": who.role },
        "assets": assets,
        "alarms": alarms.iter().map(|r| alarm_json(r)).collect::<Vec<_>>(),
        "recent_events": state.events().iter().rev().take(50).collect::<Vec<_>>(),
        "counters": {
            "messages": s.counters.messages.load(Ordering::Relaxed),
            "refused": s.counters.refused.load(Ordering::Relaxed),
            "commands_sent": s.counters.commands_sent.load(Ordering::Relaxed),
            "commands_refused": s.counters.commands_refused.load(Ordering::Relaxed),
        },
    })
}

/// The set limits the charts draw, and the longest shelve.
fn limits_json(limits: &crate::alarm::AlarmConfig) -> Value {
    let pair = |l: &crate::alarm::LocationLimits| json!({ "alert": l.alert.set_limit, "danger": l.danger.set_limit });
    json!({
        "pinion": pair(&limits.pinion),
        "wheel": pair(&limits.wheel),
        "max_shelve_s": limits.max_shelve_s,
    })
}

fn alarm_json(r: &AlarmRow) -> Value {
    json!({
        "asset": r.asset,
        "location": r.location,
        "level": r.level,
        "state": r.state,
        "active": r.active,
        "needs_acknowledgement": r.needs_acknowledgement,
        "since_ns": r.since_ns,
        "since_wall_ns": r.since_wall_ns,
        "severity": r.severity,
        "set_limit": r.set_limit,
        "reason": r.reason,
        "user": r.user,
    })
}

fn tile(a: &AssetBoard) -> Value {
    let d = a.diagnosis.as_ref();
    json!({
        "asset": a.asset,
        "node": a.node,
        "condition": a.condition(),
        "condition_label": a.condition().label(),
        "pinion_rpm": d.and_then(|d| d.operating_point.pinion_rpm),
        "pinion_torque_nm": d.and_then(|d| d.operating_point.pinion_torque_nm),
        "health_indicator": a.health_indicator(),
        "defect": a.defect(),
        "verdict": d.map(|d| d.verdict),
        "model_pending": d.is_some_and(|d| d.model_pending),
        "window_index": d.map(|d| d.window_index),
        "time_ns": d.map(|d| d.time_ns),
        "alarm_since_wall_ns": a.oldest_active_since_wall_ns(),
        "alarms": a.alarms.values().map(alarm_json).collect::<Vec<_>>(),
        "severity_trend": a.trend.iter().rev().take(60).rev()
            .map(|p| p.pinion_severity.or(p.wheel_severity))
            .collect::<Vec<_>>(),
    })
}

fn asset_json(state: &BoardState, a: &AssetBoard, who: &Principal, with_view: bool) -> Value {
    let limits = state.limits();
    let mut v = tile(a);
    v["me"] = json!({ "name": who.name, "role": who.role });
    v["limits"] = limits_json(limits);
    v["trend"] = json!(a.trend);
    v["prognosis"] = json!(a.diagnosis.as_ref().and_then(|d| d.prognosis.as_ref()));
    v["events"] = json!(a.events.iter().rev().collect::<Vec<_>>());
    v["evidence"] = a
        .alarms
        .values()
        .filter(|r| r.active || r.needs_acknowledgement)
        .max_by(|x, y| {
            x.level
                .cmp(&y.level)
                .then(x.since_wall_ns.cmp(&y.since_wall_ns))
        })
        .map(|r| json!({ "alarm": alarm_json(r), "evidence": r.evidence }))
        .unwrap_or(Value::Null);
    v["twin"] = json!(a.twin);
    v["diagnosis"] = json!(a.diagnosis.as_ref().map(|d| json!({
        "window_index": d.window_index,
        "time_ns": d.time_ns,
        "channel": d.channel,
        "verdict": d.verdict,
        "defect": d.defect,
        "sensor_fault": d.sensor_fault,
        "bank_pinion_rpm": d.bank_pinion_rpm,
        "mesh_frequency_hz": d.details.as_ref().map(|x| x.mesh_frequency_hz),
        "sidebands": d.details.as_ref().map(|x| &x.sidebands),
        "indicators": d.details.as_ref().map(|x| &x.indicators),
    })));
    v["drivetrain"] = a
        .diagnosis
        .as_ref()
        .map_or(Value::Null, |d| drivetrain_json(d, a));
    if with_view {
        v["view"] = json!(a.view);
    }
    v
}

/// What the asset page draws of a drivetrain asset's latest window: the verdict and why
/// (commissioning progress included), every gear (by stage) and bearing with its own HI and
/// the state of its alarms, and the envelope spectrum with every bearing's fault lines.
/// Null for the twin's stage (its Diagnosis has no `drivetrain`).
pub fn drivetrain_json(d: &DiagnosisMessage, a: &AssetBoard) -> Value {
    let Some(dt) = d.drivetrain.as_ref() else {
        return Value::Null;
    };
    let hi_of: BTreeMap<&str, (&Value, &Value)> = dt["health"]["components"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|c| Some((c["name"].as_str()?, (&c["health_indicator"], &c["masked"]))))
        .collect();
    let alarms_of = |name: &str| -> Value {
        a.alarms
            .values()
            .filter(|r| r.location.to_string() == name)
            .map(|r| json!({ "level": r.level, "state": r.state, "active": r.active }))
            .collect()
    };
    let component = |name: &str, extra: Value| {
        let (hi, masked) = hi_of
            .get(name)
            .copied()
            .unwrap_or((&Value::Null, &Value::Null));
        let mut c = json!({
            "name": name,
            "health_indicator": hi,
            "masked": masked.as_bool().unwrap_or(false),
            "alarms": alarms_of(name),
        });
        if let (Some(c), Some(e)) = (c.as_object_mut(), extra.as_object()) {
            c.extend(e.clone());
        }
        c
    };
    let stages: Vec<Value> = dt["stages"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|st| {
            let gears: Vec<Value> = st["gears"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|g| {
                    component(
                        g["name"].as_str().unwrap_or(""),
                        json!({ "teeth": g["teeth"], "shaft": g["shaft"], "shaft_hz": g["shaft_hz"] }),
                    )
                })
                .collect();
            json!({ "name": st["name"], "mesh_frequency_hz": st["mesh_frequency_hz"], "gears": gears })
        })
        .collect();
    let bearings: Vec<Value> = dt["bearings"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|b| {
            component(
                b["name"].as_str().unwrap_or(""),
                json!({ "shaft": b["shaft"], "ftf_hz": b["ftf_hz"], "bpfo_hz": b["bpfo_hz"],
                        "bpfi_hz": b["bpfi_hz"], "bsf_hz": b["bsf_hz"] }),
            )
        })
        .collect();
    json!({
        "verdict": d.verdict,
        "verdict_reason": d.verdict_reason,
        "health_indicator": d.health_indicator,
        "suspect": d.suspect,
        "reference_shaft": dt["reference_shaft"],
        "reference_hz": dt["reference_hz"],
        "reference_speed_source": dt["reference_speed_source"],
        "stages": stages,
        "bearings": bearings,
        "envelope_spectrum": dt["envelope_spectrum"],
    })
}
