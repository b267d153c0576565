#!/usr/bin/env bash
# Submit each orthophoto of a folder to a Delineate server, once: the scheduled submission of
# docs/scheduled-submission.md (a cron line or a systemd timer runs this).
#   scripts/submit-folder.sh INCOMING RESULTS [delineate submit options: --server, -i resolution=4, ...]
# Every INCOMING/*.tif (*.tiff) goes to road-extraction with an Idempotency-Key derived from the
# file's content (delineate submit --idempotent): a rerun, or a second run overlapping the first,
# gets the job already made for an unchanged file instead of submitting it again. Its results go
# to RESULTS/NAME/ (roads.geojson, report.json, overlay.png; job.json, the job's final status).
# The API key comes from DELINEATE_API_KEY (and the server from DELINEATE_SERVER), never the
# command line. Exits 1 when any file failed; the others are still done.
set -uo pipefail
if [ $# -lt 2 ]; then
    echo "usage: $0 INCOMING RESULTS [delineate submit options]" >&2
    exit 2
fi
incoming=$1 results=$2
shift 2
delineate=${DELINEATE:-delineate}
status=0
shopt -s nullglob
for image in "$incoming"/*.tif "$incoming"/*.tiff; do
    name=$(basename "${image%.*}")
    mkdir -p "$results/$name"
    if $delineate submit road-extraction -i "image=$image" --idempotent --quiet --overwrite \
            -o "$results/$name" "$@" > "$results/$name/job.json.partial"; then
        mv "$results/$name/job.json.partial" "$results/$name/job.json"
        echo "$image: $(basename "$results")/$name"
    else
        rm -f "$results/$name/job.json.partial"
        echo "$image: failed (above)" >&2
        status=1
    fi
done
exit $status
