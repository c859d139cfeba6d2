//! A blocking client for OpenAI-compatible chat completions (DeepSeek by default; Ollama,
//! llama.cpp, vLLM and others through `base_url`). The node calls it from a worker thread, so
//! it blocks rather than pulling an async runtime into the planner.
//!
//! The API key is a secret: it goes only into the `Authorization` header. [`LlmConfig`]'s
//! `Debug` redacts it, and every text that reaches an error or a log line and could carry it
//! (server messages, transport errors) is scrubbed of it.

use std::fmt;
use std::time::{Duration, Instant};

use reqwest::blocking::{Client, Response};
use reqwest::header::{HeaderMap, RETRY_AFTER};
use reqwest::StatusCode;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use thiserror::Error;

use crate::prompt::ChatMessage;

/// Where the caller conventionally finds the key (the client itself never reads the
/// environment, so tests and deployments decide).
pub const API_KEY_ENV: &str = "DEEPSEEK_API_KEY";

/// Server messages longer than this are cut in errors: a proxy's HTML error page is noise.
const MAX_MESSAGE_CHARS: usize = 300;

const REDACTED: &str = "<redacted>";

/// How to reach the LLM. Build it with struct update syntax over `Default`.
#[derive(Clone)]
pub struct LlmConfig {
    /// API root. The endpoint is `{base_url}/chat/completions` with trailing slashes removed
    /// first; nothing else is added or removed, so give the root exactly as the server's docs
    /// do: `https://api.deepseek.com` (or `.../v1`, DeepSeek serves both), `https://api.openai.com/v1`,
    /// `http://localhost:11434/v1` (Ollama), `http://localhost:8000/v1` (vLLM). A URL already
    /// ending in `/chat/completions` is used as it is.
    pub base_url: String,
    pub model: String,
    /// Bearer token; `None` (or empty) sends no `Authorization` header, for local servers.
    pub api_key: Option<String>,
    /// Whole-request timeout (connect, send, and reading the reply), per attempt.
    pub timeout: Duration,
    /// Retries after the first attempt, for 408, 429, 5xx, connection errors and timeouts.
    pub max_retries: u32,
    /// Delay before the first retry; doubles for each further one.
    pub initial_backoff: Duration,
    /// Cap on any retry delay, including a server's `Retry-After`.
    pub max_backoff: Duration,
    pub temperature: f64,
    /// Ask for `response_format: {"type": "json_object"}`. Turn off for servers that reject
    /// the field; the prompt demands JSON anyway and the reply is parsed strictly.
    pub json_mode: bool,
    /// `max_tokens` of the request; `None` leaves it to the server.
    pub max_tokens: Option<u32>,
}

impl Default for LlmConfig {
    fn default() -> Self {
        Self {
            base_url: "https://api.deepseek.com".to_owned(),
            model: "deepseek-chat".to_owned(),
            api_key: None,
            timeout: Duration::from_secs(30),
            max_retries: 3,
            initial_backoff: Duration::from_millis(500),
            max_backoff: Duration::from_secs(8),
            temperature: 0.0,
            json_mode: true,
            max_tokens: None,
        }
    }
}

// By hand so that the key can never reach a log through `{:?}`.
impl fmt::Debug for LlmConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LlmConfig")
            .field("base_url", &self.base_url)
            .field("model", &self.model)
            .field("api_key", &self.api_key.as_ref().map(|_| REDACTED))
            .field("timeout", &self.timeout)
            .field("max_retries", &self.max_retries)
            .field("initial_backoff", &self.initial_backoff)
            .field("max_backoff", &self.max_backoff)
            .field("temperature", &self.temperature)
            .field("json_mode", &self.json_mode)
            .field("max_tokens", &self.max_tokens)
            .finish()
    }
}

impl LlmConfig {
    /// The chat-completions URL; see [`LlmConfig::base_url`] for the rule.
    pub fn endpoint(&self) -> String {
        let base = self.base_url.trim().trim_end_matches('/');
        if base.ends_with("/chat/completions") {
            base.to_owned()
        } else {
            format!("{base}/chat/completions")
        }
    }

    /// Reads the key from `var` (usually [`API_KEY_ENV`]); an empty value counts as unset.
    pub fn with_api_key_from_env(mut self, var: &str) -> Self {
        self.api_key = std::env::var(var).ok().filter(|k| !k.trim().is_empty());
        self
    }

    fn key(&self) -> Option<&str> {
        self.api_key
            .as_deref()
            .map(str::trim)
            .filter(|k| !k.is_empty())
    }

    /// Delay before retry number `retry` (0-based): exponential, capped.
    fn backoff(&self, retry: u32) -> Duration {
        let factor = 2u32.saturating_pow(retry.min(16));
        self.initial_backoff
            .saturating_mul(factor)
            .min(self.max_backoff)
    }
}

/// Token counts as the server reports them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Usage {
    #[serde(default)]
    pub prompt_tokens: u64,
    #[serde(default)]
    pub completion_tokens: u64,
    #[serde(default)]
    pub total_tokens: u64,
}

impl std::ops::AddAssign for Usage {
    fn add_assign(&mut self, o: Self) {
        self.prompt_tokens += o.prompt_tokens;
        self.completion_tokens += o.completion_tokens;
        self.total_tokens += o.total_tokens;
    }
}

/// The assistant's answer to one chat request.
#[derive(Debug, Clone, PartialEq)]
pub struct ChatReply {
    /// The assistant message (empty if the server sent none: JSON mode may do that, and the
    /// plan parser reports it).
    pub content: String,
    pub usage: Option<Usage>,
    /// The model the server says answered.
    pub model: Option<String>,
    pub finish_reason: Option<String>,
    /// Wall time of the successful HTTP exchange (send to body read), so a benchmark can tell
    /// the server's time from the client's overhead.
    pub server_time: Duration,
    /// Wall time of the whole call, retries and backoff included.
    pub total_time: Duration,
    /// HTTP attempts made, the successful one included.
    pub attempts: u32,
}

/// Why a chat request failed. No variant holds the API key.
#[derive(Debug, Error)]
pub enum LlmError {
    #[error("invalid LLM configuration: {0}")]
    Config(String),
    #[error("the LLM request to {url} timed out (timeout {timeout:?}, {attempts} attempt(s))")]
    Timeout {
        url: String,
        timeout: Duration,
        attempts: u32,
    },
    #[error("cannot reach the LLM server at {url} ({attempts} attempt(s)): {message}")]
    Connection {
        url: String,
        attempts: u32,
        message: String,
    },
    #[error("the LLM server is rate limiting (HTTP 429, {attempts} attempt(s)): {message}")]
    RateLimited { attempts: u32, message: String },
    #[error("the LLM server failed (HTTP {status}, {attempts} attempt(s)): {message}")]
    Server {
        status: u16,
        attempts: u32,
        message: String,
    },
    #[error("the LLM server rejected the request (HTTP {status}): {message}")]
    BadRequest { status: u16, message: String },
    // The server's text is left out: some servers echo part of the key back.
    #[error(
        "the LLM server refused the API key (HTTP {status}): {}",
        if *key_set {
            "the key is wrong, expired or lacks access; check DEEPSEEK_API_KEY"
        } else {
            "no API key is set; set DEEPSEEK_API_KEY"
        }
    )]
    Unauthorized { status: u16, key_set: bool },
    #[error(
        "the LLM server answered HTTP 404 for {url}: the model {model:?} or the base URL is \
         wrong ({message})"
    )]
    NotFound {
        url: String,
        model: String,
        message: String,
    },
    #[error("the LLM server answered HTTP {status}: {message}")]
    Http { status: u16, message: String },
    #[error("the LLM server's reply is not a chat completion: {0}")]
    BadResponse(String),
}

impl LlmError {
    /// HTTP attempts made before giving up (1 for errors that are not retried).
    pub fn attempts(&self) -> u32 {
        match self {
            Self::Timeout { attempts, .. }
            | Self::Connection { attempts, .. }
            | Self::RateLimited { attempts, .. }
            | Self::Server { attempts, .. } => *attempts,
            Self::Config(_) => 0,
            _ => 1,
        }
    }
}

/// One failed attempt, before deciding whether to retry.
enum Failure {
    Retry {
        error: LlmError,
        retry_after: Option<Duration>,
    },
    Fatal(LlmError),
}

/// A reusable client (it keeps a connection pool).
pub struct LlmClient {
    config: LlmConfig,
    endpoint: String,
    http: Client,
}

impl fmt::Debug for LlmClient {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LlmClient")
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

#[derive(Deserialize)]
struct CompletionBody {
    #[serde(default)]
    choices: Vec<Choice>,
    usage: Option<Usage>,
    model: Option<String>,
}

#[derive(Deserialize)]
struct Choice {
    message: Option<AssistantMessage>,
    finish_reason: Option<String>,
}

#[derive(Deserialize)]
struct AssistantMessage {
    content: Option<String>,
}

impl LlmClient {
    pub fn new(config: LlmConfig) -> Result<Self, LlmError> {
        let endpoint = config.endpoint();
        let url = reqwest::Url::parse(&endpoint)
            .map_err(|e| LlmError::Config(format!("base_url {:?}: {e}", config.base_url)))?;
        if !matches!(url.scheme(), "http" | "https") {
            return Err(LlmError::Config(format!(
                "base_url {:?} must be http or https",
                config.base_url
            )));
        }
        if config.model.trim().is_empty() {
            return Err(LlmError::Config("model is empty".into()));
        }
        if config.timeout.is_zero() {
            return Err(LlmError::Config("timeout must be positive".into()));
        }
        let http = Client::builder()
            .timeout(config.timeout)
            .connect_timeout(config.timeout.min(Duration::from_secs(10)))
            .user_agent(concat!(
                "arm_planner-task_planner/",
                env!("CARGO_PKG_VERSION")
            ))
            .build()
            .map_err(|e| LlmError::Config(format!("cannot build the HTTP client: {e}")))?;
        Ok(Self {
            config,
            endpoint,
            http,
        })
    }

    pub fn config(&self) -> &LlmConfig {
        &self.config
    }

    pub fn endpoint(&self) -> &str {
        &self.endpoint
    }

    /// Sends the conversation and returns the assistant's reply, retrying transient failures.
    pub fn chat(&self, messages: &[ChatMessage]) -> Result<ChatReply, LlmError> {
        let started = Instant::now();
        let body = self.request_body(messages);
        let max_attempts = self.config.max_retries.saturating_add(1);
        let mut attempt = 0;
        loop {
            attempt += 1;
            tracing::debug!(
                url = %self.endpoint,
                model = %self.config.model,
                attempt,
                messages = messages.len(),
                "chat completion request"
            );
            let sent = Instant::now();
            let failure = match self.attempt(&body, attempt) {
                Ok(mut reply) => {
                    reply.server_time = sent.elapsed();
                    reply.total_time = started.elapsed();
                    reply.attempts = attempt;
                    tracing::info!(
                        attempt,
                        server_ms = reply.server_time.as_millis() as u64,
                        prompt_tokens = reply.usage.map(|u| u.prompt_tokens),
                        completion_tokens = reply.usage.map(|u| u.completion_tokens),
                        "chat completion received"
                    );
                    return Ok(reply);
                }
                Err(f) => f,
            };
            match failure {
                Failure::Fatal(error) => {
                    tracing::warn!(attempt, %error, "chat completion failed");
                    return Err(error);
                }
                Failure::Retry { error, retry_after } => {
                    if attempt >= max_attempts {
                        tracing::warn!(attempt, %error, "chat completion failed; no retries left");
                        return Err(error);
                    }
                    let delay = retry_after
                        .map(|d| d.min(self.config.max_backoff))
                        .unwrap_or_else(|| self.config.backoff(attempt - 1));
                    tracing::warn!(
                        attempt,
                        delay_ms = delay.as_millis() as u64,
                        %error,
                        "chat completion failed; retrying"
                    );
                    std::thread::sleep(delay);
                }
            }
        }
    }

    fn request_body(&self, messages: &[ChatMessage]) -> Value {
        let mut body = json!({
            "model": self.config.model,
            "messages": messages,
            "temperature": self.config.temperature,
            "stream": false,
        });
        if self.config.json_mode {
            body["response_format"] = json!({"type": "json_object"});
        }
        if let Some(n) = self.config.max_tokens {
            body["max_tokens"] = json!(n);
        }
        body
    }

    fn attempt(&self, body: &Value, attempt: u32) -> Result<ChatReply, Failure> {
        let mut request = self.http.post(&self.endpoint).json(body);
        if let Some(key) = self.config.key() {
            request = request.bearer_auth(key);
        }
        let response = request.send().map_err(|e| self.transport(e, attempt))?;
        let status = response.status();
        if status.is_success() {
            let text = response.text().map_err(|e| self.transport(e, attempt))?;
            return self.parse_completion(&text).map_err(Failure::Fatal);
        }
        Err(self.http_failure(status, response, attempt))
    }

    /// A failure without an HTTP status: connection refused or reset, or a timeout.
    fn transport(&self, e: reqwest::Error, attempts: u32) -> Failure {
        let url = self.endpoint.clone();
        let error = if e.is_timeout() {
            LlmError::Timeout {
                url,
                timeout: self.config.timeout,
                attempts,
            }
        } else if e.is_builder() {
            return Failure::Fatal(LlmError::Config(self.scrub(&error_chain(&e))));
        } else {
            LlmError::Connection {
                url,
                attempts,
                message: self.scrub(&error_chain(&e)),
            }
        };
        Failure::Retry {
            error,
            retry_after: None,
        }
    }

    fn http_failure(&self, status: StatusCode, response: Response, attempts: u32) -> Failure {
        let retry_after = retry_after(response.headers());
        // An unreadable error body still leaves the status to go by.
        let text = response.text().unwrap_or_default();
        let message = self.scrub(
            &error_message(&text)
                .unwrap_or_else(|| status.canonical_reason().unwrap_or("no message").to_owned()),
        );
        let code = status.as_u16();
        match code {
            429 => Failure::Retry {
                error: LlmError::RateLimited { attempts, message },
                retry_after,
            },
            408 | 500..=599 => Failure::Retry {
                error: LlmError::Server {
                    status: code,
                    attempts,
                    message,
                },
                retry_after,
            },
            400 | 422 => Failure::Fatal(LlmError::BadRequest {
                status: code,
                message,
            }),
            401 | 403 => Failure::Fatal(LlmError::Unauthorized {
                status: code,
                key_set: self.config.key().is_some(),
            }),
            404 => Failure::Fatal(LlmError::NotFound {
                url: self.endpoint.clone(),
                model: self.config.model.clone(),
                message,
            }),
            _ => Failure::Fatal(LlmError::Http {
                status: code,
                message,
            }),
        }
    }

    fn parse_completion(&self, text: &str) -> Result<ChatReply, LlmError> {
        let body: CompletionBody = serde_json::from_str(text).map_err(|e| {
            LlmError::BadResponse(self.scrub(&format!("{e} in {:?}", truncate(text))))
        })?;
        let Some(choice) = body.choices.into_iter().next() else {
            return Err(LlmError::BadResponse("no choices".into()));
        };
        Ok(ChatReply {
            content: choice.message.and_then(|m| m.content).unwrap_or_default(),
            usage: body.usage,
            model: body.model,
            finish_reason: choice.finish_reason,
            server_time: Duration::ZERO,
            total_time: Duration::ZERO,
            attempts: 0,
        })
    }

    /// Removes the key from text that came from outside (a server or the HTTP stack).
    fn scrub(&self, text: &str) -> String {
        match self.config.key() {
            Some(key) => text.replace(key, REDACTED),
            None => text.to_owned(),
        }
    }
}

/// `Retry-After` in seconds (an HTTP date is ignored: exponential backoff applies then).
fn retry_after(headers: &HeaderMap) -> Option<Duration> {
    let secs: f64 = headers
        .get(RETRY_AFTER)?
        .to_str()
        .ok()?
        .trim()
        .parse()
        .ok()?;
    (secs.is_finite() && secs >= 0.0).then(|| Duration::from_secs_f64(secs.min(3600.0)))
}

/// The message of an OpenAI-style error body (`{"error": {"message": ...}}`, `{"error": "..."}`,
/// `{"message": ...}`), or the start of a plain-text body.
fn error_message(text: &str) -> Option<String> {
    let text = text.trim();
    if text.is_empty() {
        return None;
    }
    let Ok(v) = serde_json::from_str::<Value>(text) else {
        return Some(truncate(text));
    };
    let msg = match &v["error"] {
        Value::String(s) => Some(s.clone()),
        Value::Object(e) => e.get("message").and_then(Value::as_str).map(str::to_owned),
        _ => None,
    }
    .or_else(|| v["message"].as_str().map(str::to_owned))
    .or_else(|| v["detail"].as_str().map(str::to_owned));
    Some(truncate(&msg.unwrap_or_else(|| text.to_owned())))
}

fn truncate(s: &str) -> String {
    let mut out: String = s.chars().take(MAX_MESSAGE_CHARS).collect();
    if s.chars().count() > MAX_MESSAGE_CHARS {
        out.push('…');
    }
    out
}

/// reqwest's top-level message is generic ("error sending request"); the cause is below it.
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let text = s.to_string();
        if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
        source = s.source();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn endpoint(base: &str) -> String {
        LlmConfig {
            base_url: base.into(),
            ..Default::default()
        }
        .endpoint()
    }

    #[test]
    fn endpoint_rule() {
        assert_eq!(
            endpoint("https://api.deepseek.com"),
            "https://api.deepseek.com/chat/completions"
        );
        assert_eq!(
            endpoint("https://api.deepseek.com/v1/"),
            "https://api.deepseek.com/v1/chat/completions"
        );
        assert_eq!(
            endpoint("http://localhost:11434/v1/chat/completions"),
            "http://localhost:11434/v1/chat/completions"
        );
    }

    #[test]
    fn backoff_doubles_and_is_capped() {
        let c = LlmConfig::default();
        let ms: Vec<u128> = (0..6).map(|i| c.backoff(i).as_millis()).collect();
        assert_eq!(ms, [500, 1000, 2000, 4000, 8000, 8000]);
        assert_eq!(c.backoff(u32::MAX), c.max_backoff);
    }

    #[test]
    fn debug_redacts_the_key() {
        let c = LlmConfig {
            api_key: Some("sk-very-secret".into()),
            ..Default::default()
        };
        let text = format!("{c:?}");
        assert!(!text.contains("sk-very-secret"), "{text}");
        assert!(text.contains(REDACTED), "{text}");
    }

    #[test]
    fn error_bodies() {
        assert_eq!(
            error_message(r#"{"error": {"message": "bad model", "type": "x"}}"#).as_deref(),
            Some("bad model")
        );
        assert_eq!(
            error_message(r#"{"error": "nope"}"#).as_deref(),
            Some("nope")
        );
        assert_eq!(error_message("plain").as_deref(), Some("plain"));
        assert_eq!(error_message("  "), None);
    }
}
