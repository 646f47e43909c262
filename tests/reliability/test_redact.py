"""Redaction of credentials in tracking URIs (the pure functions; the whole-job check with a
real server is test_tracking_server.py)."""

from __future__ import annotations

import logging

from vpcframe.tracking.redact import Redactor, install_log_redaction, redact_uri, uri_secrets


def test_userinfo_and_secret_query_values_are_masked():
    uri = "https://alice:pa%2Fss@mlflow.example.org:5000/base?token=abc123&region=eu"
    assert redact_uri(uri) == "https://***@mlflow.example.org:5000/base?token=***&region=eu"
    assert set(uri_secrets(uri)) >= {"alice:pa%2Fss", "pa%2Fss", "abc123"}


def test_password_masked_alone_and_decoded_but_not_the_user_name():
    redactor = Redactor.for_uris("postgresql+psycopg2://postgres:hunter22@db:5432/mlflow")
    text = "postgresql says: password hunter22 rejected for postgres"
    assert redactor(text) == "postgresql says: password *** rejected for postgres"
    assert Redactor.for_uris("http://u:p%40ss9@h")("got p@ss9") == "got ***"


def test_any_uri_userinfo_in_text_is_masked_and_redaction_is_idempotent():
    redactor = Redactor()
    once = redactor("overrides: ['tracking.uri=http://bob:xyz@10.0.0.1:80']")
    assert once == "overrides: ['tracking.uri=http://***@10.0.0.1:80']"
    assert redactor(once) == once
    assert redactor("sqlite:////tmp/outputs/mlflow.db") == "sqlite:////tmp/outputs/mlflow.db"


def test_log_records_are_redacted_whatever_the_handler(caplog):
    install_log_redaction(Redactor.for_uris("http://u:topsecret1@h"))
    try:
        with caplog.at_level(logging.INFO):
            logging.getLogger("vpcframe.test").info("store at %s, pw %s", "http://u:topsecret1@h",
                                                    "topsecret1")
        assert "topsecret1" not in caplog.text and "http://***@h, pw ***" in caplog.text
    finally:
        install_log_redaction(Redactor())
