"""Confuser categories from an LLM (paper Sec. III-B: "Confuser categories are generated offline by
an LLM and cached"; the paper used DeepSeek-V4-Flash).

Any OpenAI-compatible ``/chat/completions`` endpoint works (OpenAI, DeepSeek, a local ollama or
vLLM server); plain ``urllib``, no client package. Every answer is validated: a JSON object with a
list of at most three category names per requested target, the target itself (and its plural)
dropped, names normalised as the confuser table stores them. The results are merged into the
cache file through :mod:`aecnav_cli.nav.confusers`.
"""

from __future__ import annotations

import ipaddress
import json
import re
import urllib.error
import urllib.parse
import urllib.request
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


class _RefuseRedirects(urllib.request.HTTPRedirectHandler):
    """No redirect is followed: the request carries the API key, and a redirect may lead anywhere."""

    def redirect_request(self, req, fp, code, msg, headers, newurl):  # noqa: D102 (urllib's hook)
        target = urllib.parse.urlsplit(urllib.parse.urljoin(req.full_url, newurl))
        origin = f"{target.scheme}://{target.hostname}" + (f":{target.port}" if target.port else "")
        raise ConfuserLLMError(f"{req.full_url} redirected (HTTP {code}) to {origin}; not followed, so the API key "
                               "goes nowhere else: set --base-url to the address the server means")


_OPENER = urllib.request.build_opener(_RefuseRedirects)


def _post_chat(base_url: str, model: str, api_key: str | None, messages: list[dict], timeout_s: float) -> str:
    """POST one chat completion and return the first choice's message content (no redirects followed)."""
    check_endpoint(base_url, api_key)
    url = base_url.rstrip("/") + "/chat/completions"
    body = json.dumps({"model": model, "messages": messages, "temperature": 0, "stream": False}).encode()
    headers = {"Content-Type": "application/json", "Accept": "application/json"}
    if api_key:
        headers["Authorization"] = f"Bearer {api_key}"
    req = urllib.request.Request(url, data=body, headers=headers, method="POST")
    try:
        with _OPENER.open(req, timeout=timeout_s) as resp:
            raw = resp.read(MAX_REPLY_BYTES + 1)
        if len(raw) > MAX_REPLY_BYTES:
            raise ConfuserLLMError(f"{url} answered more than {MAX_REPLY_BYTES // 1024} KiB; is this a chat-completions endpoint?")
    except urllib.error.HTTPError as e:
        detail = " ".join(e.read(300).decode("utf-8", "replace").split())
        raise ConfuserLLMError(f"{url} answered HTTP {e.code} ({detail or e.reason}); check --base-url, --model and the API key") from None
    except (urllib.error.URLError, TimeoutError, OSError) as e:
        reason = getattr(e, "reason", e)
        raise ConfuserLLMError(f"cannot reach {url} ({reason}); is the server running and the URL right?") from None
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
    targets: list[str], *, base_url: str, model: str, api_key: str | None, timeout_s: float = 60
) -> dict[str, list[str]]:
    """Ask an OpenAI-compatible endpoint for up to three confusers per target.

    Args:
        targets: category names, e.g. ``["chair", "coffee machine"]``.
        base_url: the API root that ``/chat/completions`` is appended to
            (``https://api.deepseek.com/v1``, ``http://localhost:11434/v1`` for ollama).
        model: the model name the endpoint expects.
        api_key: sent as ``Authorization: Bearer``; None sends no header (local servers).
        timeout_s: per-request timeout.

    Returns:
        target (as given) -> normalised confuser names (at most three, never the target).

    Raises:
        ConfuserLLMError: unreachable endpoint, HTTP error, or an answer that fails validation.
        ValueError: no targets.
    """
    wanted = [t.strip() for t in targets if t and t.strip()]
    if not wanted:
        raise ValueError("generate_confusers: no target names given (e.g. --targets 'chair,coffee machine')")
    result: dict[str, list[str]] = {}
    try:
        for i in range(0, len(wanted), BATCH):
            chunk = wanted[i : i + BATCH]
            messages = [{"role": "system", "content": SYSTEM_PROMPT}, {"role": "user", "content": _user_prompt(chunk)}]
            content = _post_chat(base_url, model, api_key, messages, timeout_s)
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
