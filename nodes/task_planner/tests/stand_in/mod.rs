//! A local OpenAI-compatible stand-in server for the LLM client tests: real HTTP/1.1 over TCP
//! on 127.0.0.1, one thread per connection, scripted responses in order (the last one repeats),
//! and a record of every request received and of how long the server spent on each (from the
//! last byte of the request to the last byte of the answer written), so that a benchmark can
//! take the server's time out of the client's. Also used by the workspace tests
//! (tests/task_planner.rs) and the latency benchmark, through `#[path]`.
#![allow(dead_code)]

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

/// One scripted answer.
#[derive(Debug, Clone)]
pub struct Scripted {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: String,
    /// Sleep before answering (to provoke client timeouts).
    pub delay: Duration,
}

impl Scripted {
    pub fn json(status: u16, body: Value) -> Self {
        Self {
            status,
            headers: vec![("Content-Type".into(), "application/json".into())],
            body: body.to_string(),
            delay: Duration::ZERO,
        }
    }

    /// A successful chat completion whose assistant message is `content`.
    pub fn completion(content: &str) -> Self {
        Self::json(
            200,
            json!({
                "id": "chatcmpl-test",
                "object": "chat.completion",
                "model": "stand-in",
                "choices": [{
                    "index": 0,
                    "message": {"role": "assistant", "content": content},
                    "finish_reason": "stop"
                }],
                "usage": {"prompt_tokens": 100, "completion_tokens": 20, "total_tokens": 120}
            }),
        )
    }

    /// An OpenAI-style error body.
    pub fn error(status: u16, message: &str) -> Self {
        Self::json(
            status,
            json!({"error": {"message": message, "type": "test_error", "code": null}}),
        )
    }

    pub fn with_header(mut self, name: &str, value: &str) -> Self {
        self.headers.push((name.into(), value.into()));
        self
    }

    pub fn with_delay(mut self, delay: Duration) -> Self {
        self.delay = delay;
        self
    }
}

/// One request as the server saw it.
#[derive(Debug, Clone)]
pub struct Recorded {
    pub method: String,
    pub path: String,
    /// Lower-case names.
    pub headers: HashMap<String, String>,
    pub body: String,
}

impl Recorded {
    pub fn json(&self) -> Value {
        serde_json::from_str(&self.body).expect("the request body is JSON")
    }

    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .get(&name.to_ascii_lowercase())
            .map(String::as_str)
    }

    /// `messages` of the request body.
    pub fn messages(&self) -> Vec<Value> {
        self.json()["messages"]
            .as_array()
            .expect("messages is an array")
            .clone()
    }
}

pub struct StandIn {
    port: u16,
    requests: Arc<Mutex<Vec<Recorded>>>,
    served: Arc<Mutex<Vec<Duration>>>,
}

impl StandIn {
    /// Serves `script` in order; once it is used up, the last entry answers every request.
    pub fn start(script: Vec<Scripted>) -> Self {
        assert!(!script.is_empty());
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
        let port = listener.local_addr().unwrap().port();
        let requests = Arc::new(Mutex::new(Vec::new()));
        let served = Arc::new(Mutex::new(Vec::new()));
        let script = Arc::new(script);
        let recorded = Arc::clone(&requests);
        let timing = Arc::clone(&served);
        // The accept loop lives as long as the test process; each test has its own port.
        thread::spawn(move || {
            for stream in listener.incoming() {
                let Ok(stream) = stream else { continue };
                let (script, recorded) = (Arc::clone(&script), Arc::clone(&recorded));
                let timing = Arc::clone(&timing);
                // A connection per thread, so a sleeping answer does not hold up the next one.
                thread::spawn(move || serve(stream, &script, &recorded, &timing));
            }
        });
        Self {
            port,
            requests,
            served,
        }
    }

    /// Base URL to give the client (no `/v1`).
    pub fn url(&self) -> String {
        format!("http://127.0.0.1:{}", self.port)
    }

    pub fn requests(&self) -> Vec<Recorded> {
        self.requests.lock().unwrap().clone()
    }

    pub fn count(&self) -> usize {
        self.requests.lock().unwrap().len()
    }

    /// The server's own time per answered request, in the order the answers were written.
    /// An answer is counted just after its last byte is written, so a caller that has just
    /// read it may have to wait a moment: see [`StandIn::wait_served`].
    pub fn served(&self) -> Vec<Duration> {
        self.served.lock().unwrap().clone()
    }

    /// Waits (up to `timeout`) until `n` answers have been written; false if they were not.
    pub fn wait_served(&self, n: usize, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        while self.served.lock().unwrap().len() < n {
            if Instant::now() >= end {
                return false;
            }
            thread::sleep(Duration::from_micros(50));
        }
        true
    }
}

fn serve(
    stream: TcpStream,
    script: &[Scripted],
    recorded: &Mutex<Vec<Recorded>>,
    served: &Mutex<Vec<Duration>>,
) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(10)));
    let _ = stream.set_nodelay(true);
    let mut reader = BufReader::new(match stream.try_clone() {
        Ok(s) => s,
        Err(_) => return,
    });
    // Keep-alive: serve requests on this connection until the client closes it.
    while let Some(request) = read_request(&mut reader) {
        let received = Instant::now();
        let answer = {
            let mut all = recorded.lock().unwrap();
            all.push(request);
            script[(all.len() - 1).min(script.len() - 1)].clone()
        };
        thread::sleep(answer.delay);
        if write_response(&stream, &answer).is_err() {
            return;
        }
        served.lock().unwrap().push(received.elapsed());
    }
}

fn read_request(reader: &mut BufReader<TcpStream>) -> Option<Recorded> {
    let mut line = String::new();
    if reader.read_line(&mut line).ok()? == 0 {
        return None;
    }
    let mut parts = line.split_whitespace();
    let method = parts.next()?.to_owned();
    let path = parts.next()?.to_owned();
    let mut headers = HashMap::new();
    loop {
        let mut h = String::new();
        if reader.read_line(&mut h).ok()? == 0 {
            return None;
        }
        let h = h.trim_end();
        if h.is_empty() {
            break;
        }
        let (name, value) = h.split_once(':')?;
        headers.insert(name.trim().to_ascii_lowercase(), value.trim().to_owned());
    }
    let len: usize = headers
        .get("content-length")
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let mut body = vec![0; len];
    reader.read_exact(&mut body).ok()?;
    Some(Recorded {
        method,
        path,
        headers,
        body: String::from_utf8(body).ok()?,
    })
}

fn write_response(mut stream: &TcpStream, answer: &Scripted) -> std::io::Result<()> {
    let mut head = format!(
        "HTTP/1.1 {} {}\r\nContent-Length: {}\r\n",
        answer.status,
        reason(answer.status),
        answer.body.len()
    );
    for (name, value) in &answer.headers {
        head.push_str(&format!("{name}: {value}\r\n"));
    }
    head.push_str("\r\n");
    // One write: head and body in separate segments would meet Nagle's algorithm and the
    // client's delayed ACK, a ≈40 ms stall on a kept-alive connection that is nobody's time.
    let mut bytes = head.into_bytes();
    bytes.extend_from_slice(answer.body.as_bytes());
    stream.write_all(&bytes)?;
    stream.flush()
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        401 => "Unauthorized",
        403 => "Forbidden",
        404 => "Not Found",
        429 => "Too Many Requests",
        500 => "Internal Server Error",
        503 => "Service Unavailable",
        _ => "Status",
    }
}
