"""Keep credentials of a tracking URI out of everything a job writes or prints.

A URI such as ``http://user:secret@host:5000/?token=abc`` carries secrets in its userinfo and
in query parameters. :class:`Redactor` replaces them with ``***`` in any text: MLflow params
and tags, the stored ``config.yaml``, Hydra's ``.hydra/`` files, log records, stdout.
Authenticate with ``MLFLOW_TRACKING_USERNAME`` / ``MLFLOW_TRACKING_PASSWORD`` (or
``MLFLOW_TRACKING_TOKEN``) instead; MLflow reads them from the environment and nothing of
them is ever written: the values of those variables (:data:`CREDENTIAL_ENV_VARS`) are masked
too, should a config pull one in (``tracking.run_name=${oc.env:MLFLOW_TRACKING_PASSWORD}``).

Contract: ``Redactor(secrets)(text)`` returns ``text`` with every occurrence of each secret
(and of its percent-encoded form) replaced by ``***``, and with the userinfo of any
``scheme://user[:password]@`` URI in it replaced by ``***@``. Redaction is idempotent.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping
from urllib.parse import parse_qsl, quote, unquote, urlsplit

MASK = "***"

#: Query parameter names whose values are secrets (compared lower-case, substring match).
SECRET_QUERY_WORDS = ("password", "passwd", "pwd", "secret", "token", "key", "sig", "signature",
                      "credential", "auth")

#: Environment variables whose values are credentials MLflow (or the artifact stores it talks
#: to: S3, Azure, Databricks) reads: their values are masked wherever they appear, e.g. pulled
#: into the config by ``${oc.env:MLFLOW_TRACKING_PASSWORD}``. Names from
#: ``mlflow/environment_variables.py`` and MLflow's artifact repositories (checked against the
#: installed MLflow by tests/reliability/test_secrets_from_env.py).
CREDENTIAL_ENV_VARS = (
    "MLFLOW_TRACKING_PASSWORD", "MLFLOW_TRACKING_TOKEN", "MLFLOW_AUTH_ADMIN_PASSWORD",
    "MLFLOW_UC_OSS_TOKEN", "MLFLOW_FLASK_SERVER_SECRET_KEY", "MLFLOW_WEBHOOK_SECRET_ENCRYPTION_KEY",
    "AWS_SECRET_ACCESS_KEY", "AWS_SESSION_TOKEN", "AWS_BEARER_TOKEN_BEDROCK",
    "AZURE_STORAGE_CONNECTION_STRING", "AZURE_STORAGE_ACCESS_KEY", "AZURE_STORAGE_SAS_TOKEN",
    "AZURE_API_KEY", "DATABRICKS_TOKEN", "DATABRICKS_CLIENT_SECRET", "DATABRICKS_PASSWORD",
    "DATABRICKS_REFRESH_TOKEN",
)
#: Any other variable of these prefixes whose name ends with one of these words is masked too
#: (ends: ``MLFLOW_GATEWAY_RESOLVE_API_KEY_FROM_ENV`` holds ``true``, not a key).
_CREDENTIAL_ENV = re.compile(r"^(MLFLOW|AWS|AZURE|DATABRICKS|GOOGLE)_\w*"
                             r"(PASSWORD|TOKEN|SECRET|SECRET_KEY|ACCESS_KEY|API_KEY|CONNECTION_STRING)$")

_USERINFO = re.compile(r"(?P<scheme>[A-Za-z][A-Za-z0-9+.\-]*://)(?P<userinfo>[^/@\s'\"]+)@")


def uri_secrets(uri: str) -> list[str]:
    """The secret substrings of ``uri``: its userinfo, its password and the values of
    query parameters whose name looks secret. Empty for a URI without any."""
    try:
        parts = urlsplit(uri)
    except ValueError:
        return []
    found: list[str] = []
    if "@" in parts.netloc:
        userinfo = parts.netloc.rsplit("@", 1)[0]
        found.append(userinfo)
        # The password alone too (it may be printed apart from its URI); the user name alone
        # is not a secret and could be an ordinary word ("postgres").
        if ":" in userinfo and userinfo.split(":", 1)[1]:
            found.append(userinfo.split(":", 1)[1])
    for name, value in parse_qsl(parts.query, keep_blank_values=False):
        if value and any(word in name.lower() for word in SECRET_QUERY_WORDS):
            found.append(value)
    return found


def redact_uri(uri: str) -> str:
    """``uri`` with its userinfo and secret query values masked (the form safe to print)."""
    return Redactor(uri_secrets(uri))(uri)


@dataclass
class Redactor:
    """Replace known secrets (and any URI userinfo) in text; see the module docstring."""

    secrets: Iterable[str] = ()
    _needles: list[str] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        needles: set[str] = set()
        for secret in self.secrets:
            if secret and secret != MASK and len(secret) >= 3:
                needles.update({secret, unquote(secret), quote(secret, safe="")})
        # Longest first, so a userinfo "user:pw" is masked whole before "user" alone.
        self._needles = sorted(needles, key=len, reverse=True)

    @classmethod
    def for_uris(cls, *uris: str) -> "Redactor":
        return cls([s for uri in uris if uri for s in uri_secrets(str(uri))])

    def __call__(self, text: str) -> str:
        text = _USERINFO.sub(lambda m: m.group("scheme") + MASK + "@", text)
        for needle in self._needles:
            text = text.replace(needle, MASK)
        return text

    def mapping(self, values: Mapping[str, str]) -> dict[str, str]:
        return {k: self(str(v)) for k, v in values.items()}

    def rewrite_file(self, path: Path) -> None:
        """Redact a text file in place (no-op when absent or already clean)."""
        path = Path(path)
        if not path.is_file():
            return
        text = path.read_text()
        clean = self(text)
        if clean != text:
            tmp = path.with_name(path.name + ".redact.tmp")
            tmp.write_text(clean)
            tmp.replace(path)

    def rewrite_tree(self, folder: Path, suffixes: tuple[str, ...] = (".yaml", ".log")) -> None:
        """Redact every text file ending in ``suffixes`` under ``folder``."""
        folder = Path(folder)
        if folder.is_dir():
            for path in sorted(folder.rglob("*")):
                if path.suffix in suffixes:
                    self.rewrite_file(path)


_FACTORY_STATE: dict[str, object] = {}


def install_log_redaction(redactor: Redactor) -> None:
    """Redact every log record of this process from now on, whatever handler writes it.

    It wraps the log-record factory (``logging.setLogRecordFactory``), so it survives Hydra
    reconfiguring the handlers after a job (Hydra logs "Error executing job with overrides:
    [...]" through its own, freshly configured handlers). Installing again replaces the
    redactor; the original factory is wrapped once.
    """
    _FACTORY_STATE["redactor"] = redactor
    if "base" in _FACTORY_STATE:
        return
    base = logging.getLogRecordFactory()
    _FACTORY_STATE["base"] = base

    def factory(*args, **kwargs) -> logging.LogRecord:
        record = base(*args, **kwargs)
        current = _FACTORY_STATE["redactor"]
        try:
            message = record.getMessage()
        except Exception:  # a malformed record: leave it to the formatter's own error path
            return record
        clean = current(message)  # type: ignore[operator]
        if clean != message:
            record.msg, record.args = clean, None
        return record

    logging.setLogRecordFactory(factory)


class _RedactingStream:
    """A text stream that redacts what is written, then passes it on (all else delegated)."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        redactor = _FACTORY_STATE.get("redactor")
        if redactor is not None and isinstance(text, str):
            text = redactor(text)  # type: ignore[operator]
        return self._stream.write(text)

    def writelines(self, lines) -> None:
        for line in lines:
            self.write(line)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def install_redaction(redactor: Redactor) -> None:
    """Redact log records (:func:`install_log_redaction`) and everything written to
    ``sys.stdout`` / ``sys.stderr`` (Hydra writes the overrides of a failed job straight to
    stderr). Idempotent; a later call replaces the redactor (e.g. with the secrets of the
    composed config added to those of the command line)."""
    install_log_redaction(redactor)
    import sys

    for name in ("stdout", "stderr"):
        stream = getattr(sys, name)
        if stream is not None and not isinstance(stream, _RedactingStream):
            setattr(sys, name, _RedactingStream(stream))


def env_secrets(env: Mapping[str, str]) -> list[str]:
    """The values of the credential variables set in ``env`` (:data:`CREDENTIAL_ENV_VARS` and
    any name matching their pattern); empty ones left out."""
    return [value for name, value in env.items()
            if value and (name in CREDENTIAL_ENV_VARS or _CREDENTIAL_ENV.match(name))]


def secrets_of_command_line(argv: Iterable[str], env: Mapping[str, str], *uris: str) -> Redactor:
    """A redactor for the URIs given on the command line (``key=scheme://...``), in
    ``MLFLOW_TRACKING_URI`` and in ``uris``, and for the credential variables of ``env``
    (:func:`env_secrets`): all known before Hydra prints or writes anything."""
    given = [arg.split("=", 1)[-1] for arg in argv if "://" in arg]
    uri_based = Redactor.for_uris(*given, env.get("MLFLOW_TRACKING_URI", ""), *uris)
    return Redactor([*uri_based.secrets, *env_secrets(env)])


__all__ = ["CREDENTIAL_ENV_VARS", "MASK", "Redactor", "env_secrets", "install_log_redaction",
           "install_redaction", "redact_uri", "secrets_of_command_line", "uri_secrets"]
