// HTTP calls to the server. Every request carries the run's token (docs/editor.md, Security).

export const token = new URLSearchParams(location.search).get("token") || "";

/** An HTTP failure with the server's JSON error ({code, message, hint, diagnostics}) when it sent one. */
export class ApiError extends Error {
  constructor(status, body) {
    const error = (body && body.error) || {};
    super(error.message || `HTTP ${status}`);
    this.status = status;
    this.code = error.code || `HTTP ${status}`;
    this.hint = error.hint || "";
    this.diagnostics = error.diagnostics || [];
  }
}

/** fetch() with the token header; resolves to the Response, or throws ApiError on a refusal. */
export async function request(path, { method = "GET", json } = {}) {
  const headers = {};
  if (token) headers["X-PCGC-Token"] = token;
  let body;
  if (json !== undefined) {
    headers["Content-Type"] = "application/json";
    body = JSON.stringify(json);
  }
  let response;
  try {
    response = await fetch(path, { method, headers, body, credentials: "same-origin" });
  } catch (err) {
    throw new ApiError(0, { error: { code: "network", message: `${method} ${path}: ${err.message}` } });
  }
  if (!response.ok) {
    let parsed = null;
    try {
      parsed = await response.json();
    } catch {
      // not JSON: keep the status alone
    }
    throw new ApiError(response.status, parsed);
  }
  return response;
}

export async function requestJson(path, options) {
  const response = await request(path, options);
  return response.json();
}

/** The file name of a Content-Disposition header (RFC 6266: filename* wins over filename). */
export function attachmentName(disposition, fallback) {
  if (!disposition) return fallback;
  const extended = /filename\*\s*=\s*([^']*)''([^;]+)/i.exec(disposition);
  if (extended) {
    try {
      return decodeURIComponent(extended[2].trim());
    } catch {
      // malformed escape: fall through to the plain form
    }
  }
  const plain = /filename\s*=\s*("([^"]*)"|[^;]+)/i.exec(disposition);
  if (plain) return (plain[2] ?? plain[1]).trim();
  return fallback;
}
