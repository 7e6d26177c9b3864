#!/usr/bin/env bash
# The OpenAPI document is the truth: start the real grainfrac-server binary on loopback with a
# throwaway database and both tokens, validate the document it serves as OpenAPI 3.1
# (openapi-spec-validator), then let schemathesis send it bounded generated traffic (each token
# kind on its own routes) and fail on any finding: an undocumented status, a schema-valid request refused,
# a response that does not match its schema, a secured route that answers without its token...
# Last, a Python client generated from the document (openapi-python-client) does one submit ->
# status -> stats round trip (round_trip.py), and real answers with crack states and null moduli
# are validated against their schemas (real_responses.py).
#
# Usage: server/tests/openapi/check.sh [SERVER_BINARY]
#   SERVER_BINARY          default target/debug/grainfrac-server (build it first)
#   GRAINFRAC_OPENAPI_VENV Python venv with the tools; default target/ci-venv, created (with
#                          GRAINFRAC_PYTHON or python3) and given the pinned versions below
#                          unless it already has them
#   SCHEMATHESIS_SEED      default fixed, so a CI failure reproduces; set another to explore
#   SCHEMATHESIS_EXAMPLES  test cases per operation and phase (default 20)
set -euo pipefail
cd "$(dirname "$0")/../../.."
root=$(pwd)

SCHEMATHESIS_VERSION=4.32.5
SPEC_VALIDATOR_VERSION=0.9.0
PYTHON_CLIENT_VERSION=0.29.1

bin=$(readlink -f "${1:-target/debug/grainfrac-server}")
[ -x "$bin" ] || { echo "no server binary at $bin: cargo build -p grainfrac-server" >&2; exit 2; }
venv=$(realpath -m "${GRAINFRAC_OPENAPI_VENV:-$root/target/ci-venv}")
seed=${SCHEMATHESIS_SEED:-20261218}
examples=${SCHEMATHESIS_EXAMPLES:-20}

pins="schemathesis==$SCHEMATHESIS_VERSION openapi-spec-validator==$SPEC_VALIDATOR_VERSION openapi-python-client==$PYTHON_CLIENT_VERSION"
if [ "$(cat "$venv/.grainfrac-pins" 2>/dev/null)" != "$pins" ]; then
  echo "== python venv $venv: $pins"
  [ -x "$venv/bin/pip" ] || "${GRAINFRAC_PYTHON:-python3}" -m venv "$venv"
  # shellcheck disable=SC2086 # the pins are words
  "$venv/bin/pip" install -q --disable-pip-version-check $pins
  echo "$pins" >"$venv/.grainfrac-pins"
fi

work=$(mktemp -d)
server_pid=
cleanup() {
  if [ -n "$server_pid" ]; then kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

port=$("$venv/bin/python" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
base=http://127.0.0.1:$port
submitter=openapi-check-submitter
worker=openapi-check-worker
"$bin" --db "$work/check.sqlite" --listen "127.0.0.1:$port" \
  --submitter-token "$submitter" --worker-token "$worker" >"$work/server.log" 2>&1 &
server_pid=$!
for _ in $(seq 100); do
  curl -fsS "$base/healthz" >/dev/null 2>&1 && break
  kill -0 "$server_pid" 2>/dev/null || { cat "$work/server.log" >&2; echo "server exited" >&2; exit 1; }
  sleep 0.1
done
curl -fsS "$base/api/v1/openapi.json" -o "$work/openapi.json"

echo "== openapi-spec-validator"
"$venv/bin/openapi-spec-validator" "$work/openapi.json"

# Each token kind on its own routes (and no token on the open ones). The one check switched off,
# on two operations, is where the document cannot say everything the server checks:
# - POST /api/v1/sweeps: `scene` and `axes` are validated by the scene parser, so a random
#   schema-valid scene is rightly refused (422 invalid_scene);
# - POST /api/v1/jobs/{job}/result: JSON Schema counts 421.0 as an integer, serde's integer
#   fields of the summary do not (422 naming the field), and the document has no way to say so.
# Every other check, negative-data rejection included, stays on for them.
cat >"$work/schemathesis.toml" <<TOML
[[operations]]
include-path-regex = "^/api/v1/sweeps"
headers = { Authorization = "Bearer $submitter" }

[[operations]]
include-path-regex = "^/api/v1/jobs/"
headers = { Authorization = "Bearer $worker" }

[[operations]]
include-operation-id = ["submit", "result"]
checks.positive_data_acceptance.enabled = false
TOML

echo "== schemathesis $SCHEMATHESIS_VERSION: $examples examples per operation and phase, seed $seed"
status=0
(cd "$work" && timeout 600 "$venv/bin/schemathesis" --config-file "$work/schemathesis.toml" \
  run "$base/api/v1/openapi.json" \
  --url "$base" \
  --max-examples "$examples" \
  --seed "$seed" \
  --request-timeout 10 \
  --generation-database none \
  --no-color) || status=1

echo "== openapi-python-client $PYTHON_CLIENT_VERSION: generated client, submit -> status -> stats"
cat >"$work/client.yaml" <<YAML
project_name_override: grainfrac_client
package_name_override: grainfrac_client
content_type_overrides:
  image/svg+xml: text/plain
YAML
(cd "$work" && "$venv/bin/openapi-python-client" generate --path openapi.json --meta none \
  --config client.yaml --output-path "$work/client/grainfrac_client" >"$work/generate.log" 2>&1) ||
  { cat "$work/generate.log" >&2; status=1; }
if [ -d "$work/client/grainfrac_client" ]; then
  "$venv/bin/python" server/tests/openapi/round_trip.py "$work/client" "$base" "$submitter" \
    scenes/ucs-granite.json || status=1
fi

echo "== real /stats and /results answers (crack states, null E and nu) against their schemas"
"$venv/bin/python" server/tests/openapi/real_responses.py "$bin" || status=1

if [ "$status" != 0 ]; then
  echo "the OpenAPI check failed (above); the end of the server log:" >&2
  tail -50 "$work/server.log" >&2
fi
exit "$status"
