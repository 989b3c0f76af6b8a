#!/usr/bin/env bash
# KDMR Tuner with curl: design gains, post a run, fetch it back, export CSV, list runs, open
# the share link, and see the error answers.
#
#   examples/curl_walkthrough.sh [BASE_URL]      # default http://127.0.0.1:8000
#
# Needs curl and python3 (to pick fields out of the JSON). Stops at the first failure.
set -euo pipefail
BASE=${1:-http://127.0.0.1:8000}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
field() { python3 -c "import json, sys; print(json.load(sys.stdin)$1)"; }
post() { curl -fsS "$BASE$1" -H 'content-type: application/json' -d "$2"; }

echo "== 1. is the server up?"
curl -fsS "$BASE/healthz"; echo

echo "== 2. LQR gains of Model 1 (fixed ZMP, eq. 22) on the pitch axis"
post /api/v1/lqr '{"axis": "pitch", "preset": "fixed-zmp"}' | field '["K"]'

echo "== 3. run Fig. 5 left (3.5 m/s step at 1 s); JSON series at 50 Hz"
post '/api/v1/runs?output_hz=50' '{"preset": "paper-fig5-left"}' > "$TMP/run.json"
ID=$(field '["id"]' < "$TMP/run.json")
echo "id          $ID"
echo "share_url   $(field '["share_url"]' < "$TMP/run.json")"
echo "series      $(field '["series_hz"]' < "$TMP/run.json") Hz," \
     "$(python3 -c 'import json, sys; print(len(json.load(sys.stdin)["series"]["t_s"]))' \
        < "$TMP/run.json") samples"
echo "peak accel  $(field '["metrics"]["pitch"]["peak_accel_g"]' < "$TMP/run.json") g"

echo "== 4. the same scenario again gives the same id (nothing is run twice)"
AGAIN=$(post /api/v1/runs '{"preset": "paper-fig5-left", "dt_s": 0.001}' | field '["id"]')
echo "$AGAIN"
[ "$AGAIN" = "$ID" ]

echo "== 5. fetch the stored run (e.g. after a restart, on another machine)"
curl -fsS "$BASE/api/v1/runs/$ID?output_hz=10" | field '["metrics"]["pitch"]["undershoot_mps"]'

echo "== 6. every series at full rate as CSV (opens in a spreadsheet)"
curl -fsS -o "$TMP/series.csv" "$BASE/api/v1/runs/$ID/series.csv"
head -n 1 "$TMP/series.csv" | cut -c 1-100
echo "$(($(wc -l < "$TMP/series.csv") - 1)) rows"

echo "== 7. the three newest runs (then ?before=<next_before> for older ones)"
curl -fsS "$BASE/api/v1/runs?limit=3" | python3 -c '
import json, sys
page = json.load(sys.stdin)
for run in page["items"]:
    print(run["id"], run["created_at"], run["preset"], run["metrics"]["pitch"]["peak_accel_g"])
print("next_before:", page["next_before"])'

echo "== 8. the share page is HTML for a browser"
curl -fsS -o /dev/null -w '%{http_code} %{content_type}\n' "$BASE/r/$ID"

echo "== 9. errors: unknown id -> 404, malformed id -> 422, bad output_hz -> 422"
curl -sS -w '  -> %{http_code}\n' "$BASE/api/v1/runs/aaaaaaaaaaaaaaaa"
curl -sS -w '  -> %{http_code}\n' "$BASE/api/v1/runs/not-an-id"
curl -sS -w '  -> %{http_code}\n' "$BASE/api/v1/runs/$ID?output_hz=0"
