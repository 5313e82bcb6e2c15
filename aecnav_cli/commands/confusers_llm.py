"""Confuser categories from an LLM (paper Sec. III-B: "Confuser categories are generated offline by
an LLM and cached"; the paper used DeepSeek-V4-Flash).

Any OpenAI-compatible ``/chat/completions`` endpoint works (OpenAI, DeepSeek, a local ollama or
vLLM server); plain ``http.client``, no client package. The request goes to ``base_url`` itself: proxy
variables (``http_proxy``, ``HTTPS_PROXY``, ...) are ignored, a proxy is used only when named (``--proxy``
or ``AECNAV_LLM_PROXY``) and only for an https URL; no redirect is followed; connecting, each read and
the whole request are bounded in time. Every answer is validated: a JSON object with a
list of at most three category names per requested target, the target itself (and its plural)
dropped, names normalised as the confuser table stores them. The results are merged into the
cache file through :mod:`aecnav_cli.nav.confusers`.
"""

from __future__ import annotations

import contextlib
import http.client
import ipaddress
import json
import re
import socket
import ssl
import threading
import time
import urllib.parse
from pathlib import Path

from aecnav_cli.errors import AecnavError
from aecnav_cli.nav.confusers import MAX_CONFUSERS, ConfuserEntry, ConfuserTable, load_confusers, normalise_name

BATCH = 20
"""Targets per request: short enough for small local models to answer reliably."""
MAX_REPLY_BYTES = 4 << 20
"""Largest reply read (4 MiB): an answer for 20 targets is a few KiB."""

SYSTEM_PROMPT = (
    "You help an object-search robot avoid false detections. For each target object category you are "
    "given, name up to three OTHER common indoor object categories that an open-vocabulary detector "
    "is most likely to confuse with it because they look similar (shape, size, material, context). "
    "Never repeat the target itself or a synonym or plural of it. Answer with one JSON object only, "
    "no prose: keys are the target names exactly as given, values are lists of short lowercase "
    "category names."
)


class ConfuserLLMError(AecnavError, ValueError):
    """The endpoint could not be reached, or its answer failed validation."""


def _same_category(a: str, b: str) -> bool:
    """Whether ``b`` names ``a`` (case, separators, simple plurals), by the confuser table's own lookup."""
    return b in ConfuserTable({a: ConfuserEntry(())})


def _user_prompt(targets: list[str]) -> str:
    example = {targets[0]: ["...", "...", "..."]}
    return f"Targets: {json.dumps(targets)}\nAnswer format: {json.dumps(example)}"


_USERINFO = re.compile(r"(?i)\b([a-z][a-z0-9+.-]*://)[^/@\s]*@")


def scrub(text: str, secrets: list[str]) -> str:
    """``text`` with every secret (and its URL-encoded form) and every URL's user:password@ masked."""
    text = _USERINFO.sub(r"\1***@", str(text))
    for secret in secrets:
        if secret and len(secret) >= 4:
            for form in {secret, urllib.parse.quote(secret, safe=""), urllib.parse.quote_plus(secret)}:
                text = text.replace(form, "***")
    return text


def _is_loopback(host: str | None) -> bool:
    if not host:
        return False
    if host.lower() in ("localhost", "localhost.localdomain") or host.lower().endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_endpoint(base_url: str, api_key: str | None) -> None:
    """Refuse URLs that would leak the key: credentials in the URL, or a key over plain http off loopback.

    Raises:
        ConfuserLLMError: one line, with the URL's credentials masked.
    """
    parts = urllib.parse.urlsplit(base_url)
    shown = scrub(base_url, [api_key or ""])
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise ConfuserLLMError(f"--base-url {shown}: expected an http(s) URL such as https://api.deepseek.com/v1")
    if parts.username is not None or parts.password is not None:
        raise ConfuserLLMError(f"--base-url {shown}: the URL carries credentials; remove them and put the key in the "
                               "environment variable that --api-key-env names")
    if api_key and parts.scheme == "http" and not _is_loopback(parts.hostname):
        raise ConfuserLLMError(f"--base-url {shown}: plain http would send the API key unencrypted; use https "
                               "(plain http is accepted only on loopback, e.g. http://127.0.0.1:11434/v1)")


CONNECT_TIMEOUT_S = 10.0
"""Longest wait for the TCP (and TLS) connection, seconds."""
READ_TIMEOUT_S = 30.0
"""Longest wait for any one read: a server silent this long is given up on."""
DEFAULT_TIMEOUT_S = 120.0
"""Default bound on one whole request, seconds: connecting, sending and reading the whole answer. A
server that trickles its answer byte by byte is given up on when it runs out (``--timeout``)."""
PROXY_ENV = "AECNAV_LLM_PROXY"
"""The environment variable that may name a proxy (``http://host:port``); ``http_proxy`` and its kin are ignored."""


def check_proxy(proxy: str | None, base_url: str) -> tuple[str, int] | None:
    """``(host, port)`` of the proxy the user named, or None; refuses one for a non-https base URL
    (a proxy would read the key in clear text) and one whose URL carries credentials."""
    if not proxy:
        return None
    parts = urllib.parse.urlsplit(proxy if "://" in proxy else f"http://{proxy}")
    if parts.scheme != "http" or not parts.hostname:
        raise ConfuserLLMError(f"--proxy {scrub(proxy, [])}: expected http://HOST:PORT (the request to an https "
                               "--base-url goes through it encrypted, as a CONNECT tunnel)")
    if parts.username is not None or parts.password is not None:
        raise ConfuserLLMError(f"--proxy {scrub(proxy, [])}: proxy credentials are not supported; use a proxy without them")
    if urllib.parse.urlsplit(base_url).scheme != "https":
        raise ConfuserLLMError(f"--proxy {scrub(proxy, [])} with --base-url {scrub(base_url, [])}: a proxy would see a plain "
                               "http request, the API key included; use an https --base-url, or no proxy")
    try:
        port = parts.port or 8080
    except ValueError:
        raise ConfuserLLMError(f"--proxy {scrub(proxy, [])}: the port is not a number") from None
    return parts.hostname, port


def _abort(conn: http.client.HTTPConnection) -> None:
    """End a request in flight (the total time ran out): a blocked read returns at once."""
    sock = conn.sock
    if sock is not None:
        with contextlib.suppress(OSError):
            sock.shutdown(socket.SHUT_RDWR)


def _post(url: str, body: bytes, headers: dict[str, str], timeout_s: float,
          proxy: tuple[str, int] | None) -> tuple[int, dict[str, str], bytes]:
    """POST ``body`` to ``url`` with ``http.client``: no proxy from the environment, no redirect followed,
    at most ``CONNECT_TIMEOUT_S`` to connect, ``READ_TIMEOUT_S`` per read and ``timeout_s`` in all.

    Returns (status, headers, at most MAX_REPLY_BYTES + 1 bytes of body).
    """
    parts = urllib.parse.urlsplit(url)
    https = parts.scheme == "https"
    port = parts.port or (443 if https else 80)
    connect_s, read_s = min(CONNECT_TIMEOUT_S, timeout_s), min(READ_TIMEOUT_S, timeout_s)
    if https:
        context = ssl.create_default_context()
        if proxy is not None:
            conn = http.client.HTTPSConnection(proxy[0], proxy[1], timeout=connect_s, context=context)
            conn.set_tunnel(parts.hostname, port)
        else:
            conn = http.client.HTTPSConnection(parts.hostname, port, timeout=connect_s, context=context)
    else:
        conn = http.client.HTTPConnection(parts.hostname, port, timeout=connect_s)
    timer = threading.Timer(timeout_s, _abort, args=(conn,))
    timer.daemon = True
    deadline = time.monotonic() + timeout_s
    timer.start()
    try:
        conn.connect()
        conn.sock.settimeout(read_s)
        target = parts.path + (f"?{parts.query}" if parts.query else "")
        conn.request("POST", target or "/", body=body, headers=headers)
        resp = conn.getresponse()
        chunks, size = [], 0
        while size <= MAX_REPLY_BYTES:
            if time.monotonic() > deadline:
                raise TimeoutError("the total time ran out")
            chunk = resp.read1(65536) if hasattr(resp, "read1") else resp.read(65536)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        return resp.status, {k.lower(): v for k, v in resp.getheaders()}, b"".join(chunks)
    except (OSError, http.client.HTTPException) as exc:
        if time.monotonic() >= deadline - 0.05:
            raise TimeoutError(f"no whole answer within {timeout_s:g} s") from None
        if isinstance(exc, socket.timeout):
            raise TimeoutError(f"connected, but no byte for {read_s:g} s" if conn.sock is not None
                               else f"no connection within {connect_s:g} s") from None
        raise
    finally:
        timer.cancel()
        conn.close()


def _post_chat(base_url: str, model: str, api_key: str | None, messages: list[dict], timeout_s: float,
               proxy: str | None = None) -> str:
    """POST one chat completion and return the first choice's message content (no redirects followed,
    no proxy unless ``proxy`` names one, the whole request bounded by ``timeout_s``)."""
    check_endpoint(base_url, api_key)
    via = check_proxy(proxy, base_url)
    url = base_url.rstrip("/") + "/chat/completions"
    body = json.dumps({"model": model, "messages": messages, "temperature": 0, "stream": False}).encode()
    headers = {"Content-Type": "application/json", "Accept": "application/json"}
    if api_key:
        headers["Authorization"] = f"Bearer {api_key}"
    try:
        status, reply_headers, raw = _post(url, body, headers, timeout_s, via)
    except TimeoutError as e:
        raise ConfuserLLMError(f"gave up on {url} ({e}); the server is too slow or trickling its answer: check it, "
                               "or raise --timeout") from None
    except (OSError, http.client.HTTPException) as e:
        reason = getattr(e, "reason", None) or str(e) or type(e).__name__
        raise ConfuserLLMError(f"cannot reach {url} ({reason}); is the server running and the URL right?") from None
    if 300 <= status < 400:
        target = urllib.parse.urlsplit(urllib.parse.urljoin(url, reply_headers.get("location", "")))
        origin = f"{target.scheme}://{target.hostname}" + (f":{target.port}" if target.port else "")
        raise ConfuserLLMError(f"{url} redirected (HTTP {status}) to {origin}; not followed, so the API key "
                               "goes nowhere else: set --base-url to the address the server means")
    if status >= 400:
        detail = " ".join(raw[:300].decode("utf-8", "replace").split())
        raise ConfuserLLMError(f"{url} answered HTTP {status} ({detail or 'no detail'}); check --base-url, --model and the API key")
    if len(raw) > MAX_REPLY_BYTES:
        raise ConfuserLLMError(f"{url} answered more than {MAX_REPLY_BYTES // 1024} KiB; is this a chat-completions endpoint?")
    try:
        content = json.loads(raw)["choices"][0]["message"]["content"]
    except (ValueError, KeyError, IndexError, TypeError):
        raise ConfuserLLMError(f"{url} did not return an OpenAI-style chat completion: {raw[:200]!r}") from None
    if not isinstance(content, str):
        raise ConfuserLLMError(f"{url}: the completion has no text content")
    return content


def _json_object(content: str) -> dict:
    """The JSON object in a reply, tolerating a ```json fence or a sentence around it."""
    text = re.sub(r"^```(?:json)?\s*|\s*```$", "", content.strip())
    try:
        data = json.loads(text)
    except ValueError:
        start, end = text.find("{"), text.rfind("}")
        try:
            data = json.loads(text[start : end + 1]) if 0 <= start < end else None
        except ValueError:
            data = None
    if not isinstance(data, dict):
        raise ConfuserLLMError(f"the LLM's answer is not a JSON object: {content[:160]!r}")
    return data


def validate_answer(targets: list[str], data: dict) -> dict[str, list[str]]:
    """Check one answer and return target (as given) -> normalised confusers.

    Raises:
        ConfuserLLMError: a target is missing, its value is not a list of strings, or it has more
            than three entries.
    """
    by_norm = {normalise_name(k): v for k, v in data.items() if isinstance(k, str)}
    out: dict[str, list[str]] = {}
    for target in targets:
        key = normalise_name(target)
        value = data.get(target, by_norm.get(key))
        if value is None:
            raise ConfuserLLMError(f"the LLM's answer has no entry for target {target!r}")
        if not isinstance(value, list) or not all(isinstance(v, str) and v.strip() for v in value):
            raise ConfuserLLMError(f"the LLM's confusers for {target!r} are not a list of names: {value!r}")
        if len(value) > MAX_CONFUSERS:
            raise ConfuserLLMError(f"the LLM gave {len(value)} confusers for {target!r}; at most {MAX_CONFUSERS} are allowed")
        names: list[str] = []
        for v in value:
            n = normalise_name(v)
            if not _same_category(key, n) and n not in names:
                names.append(n)
        out[target] = names
    return out


def generate_confusers(
    targets: list[str], *, base_url: str, model: str, api_key: str | None, timeout_s: float = DEFAULT_TIMEOUT_S,
    proxy: str | None = None,
) -> dict[str, list[str]]:
    """Ask an OpenAI-compatible endpoint for up to three confusers per target.

    Args:
        targets: category names, e.g. ``["chair", "coffee machine"]``.
        base_url: the API root that ``/chat/completions`` is appended to
            (``https://api.deepseek.com/v1``, ``http://localhost:11434/v1`` for ollama).
        model: the model name the endpoint expects.
        api_key: sent as ``Authorization: Bearer``; None sends no header (local servers).
        timeout_s: the bound on each whole request (connect, send, read the answer), seconds; a
            connection also gives up after ``CONNECT_TIMEOUT_S`` and a silence after ``READ_TIMEOUT_S``.
        proxy: ``http://host:port`` of a proxy to tunnel through (https base URLs only); None: no proxy,
            whatever ``http_proxy`` and its kin say.

    Returns:
        target (as given) -> normalised confuser names (at most three, never the target).

    Raises:
        ConfuserLLMError: unreachable endpoint, HTTP error, or an answer that fails validation.
        ValueError: no targets.
    """
    import math

    if not (isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s) and 0 < timeout_s <= 3600):
        raise ConfuserLLMError(f"--timeout {timeout_s!r}: expected seconds in (0, 3600]")
    wanted = [t.strip() for t in targets if t and t.strip()]
    if not wanted:
        raise ValueError("generate_confusers: no target names given (e.g. --targets 'chair,coffee machine')")
    result: dict[str, list[str]] = {}
    try:
        for i in range(0, len(wanted), BATCH):
            chunk = wanted[i : i + BATCH]
            messages = [{"role": "system", "content": SYSTEM_PROMPT}, {"role": "user", "content": _user_prompt(chunk)}]
            content = _post_chat(base_url, model, api_key, messages, timeout_s, proxy)
            result.update(validate_answer(chunk, _json_object(content)))
    except ConfuserLLMError as exc:  # a server may echo the key (an error body, a URL): never show it
        raise ConfuserLLMError(scrub(exc, [api_key or ""])) from None
    return result


def merge_generated(
    generated: dict[str, list[str]], *, model: str, path: Path | str | None = None, overwrite: bool = False
) -> tuple[ConfuserTable, list[str]]:
    """Merge generated confusers into the cache file (``source = "llm:<model>"``) and save it atomically.

    ``path`` None uses the table ``load_confusers()`` finds. Returns (table, changed targets).
    """
    if path is not None and not Path(path).is_file():
        table = ConfuserTable(path=Path(path))  # a new cache file
    else:
        table = load_confusers(path)
    if table.path is None:
        raise ConfuserLLMError("no confuser cache file found (configs/confusers.json); pass the file to write")
    changed = table.merge(generated, source=f"llm:{model}", overwrite=overwrite)
    if changed:
        table.save()
    return table, changed
