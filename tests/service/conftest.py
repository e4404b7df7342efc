"""Tests of the HTTP service (service/): they need the `service` extra; the page
test also needs Chromium (installed by .ci/run). Shared helpers are in
service_fixtures.py beside this file."""
