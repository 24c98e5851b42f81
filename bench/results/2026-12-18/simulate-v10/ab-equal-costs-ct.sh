#!/bin/bash
# The CT head rows of ab-equal-costs.sh for one build: BIN (a bin folder), run from the repository root.
BIN=${BIN:-build/bin}
run() { # bin scene r c blocks tilesPaper net cost
  for sch in paper ready; do
    if [ $sch = paper ]; then t="--tiles $6"; else t=""; fi
    $1/ertvr simulate $2 --renderers $3 --compositors $4 --blocks $5 $t --network $7 --cost $8 --views 2 --schedule $sch --no-reference --stats /tmp/ab-v10.json --out /tmp/ab-v10.exr >/dev/null 2>&1
    python3 -c "
import json,statistics as st;f=json.load(open('/tmp/ab-v10.json'))['frames'];print('$1 $(basename $2) p=$(($3+$4)) $7 $sch %.3f'%st.mean(x['wall_ms'] for x in f))"
  done
}
CT=25.66,1.08,3.53,1788
for net in 10,2 2,12.5; do
  run $BIN deploy/scenes/ct-head.json 27 5 7x7x7 22x22 $net $CT
  run $BIN deploy/scenes/ct-head.json 55 9 8x8x8 18x18 $net $CT
  run $BIN deploy/scenes/ct-head.json 109 19 8x8x8 14x14 $net $CT
done
