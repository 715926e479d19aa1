//! Test support for `tests/python/test_cdr.py`: CDR bytes of one fixed sample value of
//! every hgq_msgs type, encoded exactly as RustDDS / ros2-client put them on the wire.
//!
//! * `cdr_dump` prints `{"package/Name": "hex of CDR bytes (with the 4-byte
//!   encapsulation header)", ...}`.
//! * `cdr_dump --values` prints `{"package/Name": <sample as JSON>, ...}`.
//! * `cdr_dump --check` reads `{"package/Name": "hex", ...}` (e.g. rclpy's bytes) on
//!   stdin, decodes each as that type and prints `{"package/Name": {"equal": bool,
//!   "consumed": n, "payload_len": n, "decoded": <JSON>, "error": null | "..."}}`,
//!   where `equal` compares the decoded value with the Rust sample and `consumed` is
//!   the number of payload bytes (after the header) the decoder read.

// The round-trip closure of the shared samples is used by the Rust tests only.
#[allow(dead_code)]
#[path = "../tests/support/mod.rs"]
mod support;

use serde_json::{json, Map, Value};
use std::io::Read;
use support::samples;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(s: &str) -> Result<Vec<u8>, String> {
    if !s.len().is_multiple_of(2) {
        return Err("odd hex length".into());
    }
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).map_err(|e| e.to_string()))
        .collect()
}

fn main() {
    let mode = std::env::args().nth(1).unwrap_or_default();
    let all = samples::all();
    let mut out = Map::new();
    match mode.as_str() {
        "" => {
            for s in &all {
                out.insert(s.key.clone(), Value::String(hex(&s.cdr)));
            }
        }
        "--values" => {
            for s in &all {
                out.insert(s.key.clone(), s.json.clone());
            }
        }
        "--check" => {
            let mut input = String::new();
            std::io::stdin()
                .read_to_string(&mut input)
                .expect("read stdin");
            let req: Map<String, Value> = serde_json::from_str(&input).expect("JSON object");
            for (key, v) in req {
                let res = match (all.iter().find(|s| s.key == key), v.as_str()) {
                    (None, _) => json!({"error": format!("unknown type {key}")}),
                    (_, None) => json!({"error": "value is not a hex string"}),
                    (Some(s), Some(h)) => {
                        match unhex(h).and_then(|b| Ok(((s.check)(&b)?, b.len() - 4))) {
                            Ok((v, payload_len)) => json!({
                                "equal": v.equal, "consumed": v.consumed,
                                "payload_len": payload_len, "decoded": v.decoded,
                                "error": null}),
                            Err(e) => json!({"error": e}),
                        }
                    }
                };
                out.insert(key, res);
            }
        }
        other => {
            eprintln!("usage: cdr_dump [--values | --check < hex.json]  (got {other:?})");
            std::process::exit(2);
        }
    }
    println!(
        "{}",
        serde_json::to_string_pretty(&Value::Object(out)).unwrap()
    );
}
