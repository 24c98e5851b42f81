# Bad input cases; see tests/services/CMakeLists.txt for ertvr_bad_input().
#
# bad_input(NAME CASE REGEX COMMAND...): one row of the table in docs/bad-input.md. CASE says what is
# wrong (no semicolons); REGEX must match the message; expect_failure.sh also checks the exit code
# and that nothing is left in @OUT@. tests/services/bad_input_table.py runs every test labelled
# bad-input and prints the table with the messages they really get.
function(bad_input name case regex)
  ertvr_bad_input(${name} "${regex}" ${ARGN})
  set_tests_properties(cli/bad-input/${name} PROPERTIES LABELS bad-input ENVIRONMENT "BAD_INPUT_CASE=${case}")
endfunction()
function(describe_bad_input name case)
  set_tests_properties(cli/bad-input/${name} PROPERTIES LABELS bad-input ENVIRONMENT "BAD_INPUT_CASE=${case}")
endfunction()
set(slab ${CMAKE_SOURCE_DIR}/deploy/scenes/slab.json)
set(render_bin $<TARGET_FILE_DIR:ertvr>/ertvr-render)
set(composite_bin $<TARGET_FILE_DIR:ertvr>/ertvr-composite)

# The cases defined in CMakeLists.txt, described for the table.
describe_bad_input(missing-scene-file "scene file does not exist")
describe_bad_input(invalid-json "scene file is not JSON (a stray comma)")
describe_bad_input(unknown-key "misspelt key in the scene (render.stepp)")
describe_bad_input(negative-step "render.step < 0")
describe_bad_input(missing-volume-file "volume file does not exist")
describe_bad_input(truncated-raw "raw volume shorter than its dims (10 bytes for 4x4x4)")
describe_bad_input(truncated-nrrd "NRRD data shorter than its sizes")
describe_bad_input(eye-at-centre "camera eye equal to its centre")
describe_bad_input(bad-out-extension "--out neither .png nor .exr")
describe_bad_input(zero-views "--views 0")
describe_bad_input(info-missing-file "ertvr info on a missing file")
describe_bad_input(info-bad-dims "ertvr info --dims with two numbers")
describe_bad_input(unresolvable-cluster-host "cluster file naming a host that does not resolve")

# ---- The scene file: syntax, types, ranges.
bad_input(scene-empty-file "scene file of 0 bytes" "empty.json: invalid JSON"
  ${ertvr} render ${bad}/empty.json --out @OUT@/a.png)
bad_input(scene-not-an-object "scene is a JSON array" "top-level-array.json: .top level.: expected an object"
  ${ertvr} render ${bad}/top-level-array.json --out @OUT@/a.png)
bad_input(scene-is-a-folder "scene path is a folder" "bad-input: cannot open scene file"
  ${ertvr} render ${bad} --out @OUT@/a.png)
bad_input(step-wrong-type "wrong type: render.step is a string" "render.step: expected a number in .0, 64., got \"1\""
  ${ertvr} render ${bad}/step-is-string.json --out @OUT@/a.png)
bad_input(width-not-integer "wrong type: image.width is 64.5" "image.width: expected an integer in .1, 16384., got 64.5"
  ${ertvr} render ${bad}/width-not-integer.json --out @OUT@/a.png)
bad_input(zero-size-image "zero-size image (image.width 0)" "image.width: expected an integer in .1, 16384., got 0"
  ${ertvr} render ${bad}/zero-size-image.json --out @OUT@/a.png)
bad_input(missing-transfer-function "required key missing (transfer_function)" "missing required key 'transfer_function'"
  ${ertvr} render ${bad}/missing-transfer-function.json --out @OUT@/a.png)
bad_input(empty-transfer-function "transfer function without points" "transfer_function.points: expected a non-empty array"
  ${ertvr} render ${bad}/empty-transfer-points.json --out @OUT@/a.png)
bad_input(colour-two-components "colour with 2 components" "points.0..color: expected an array of 3 numbers in .0, 1., got .1,1."
  ${ertvr} render ${bad}/colour-two-components.json --out @OUT@/a.png)
bad_input(opacity-above-one "opacity 1.5" "points.0..opacity: expected a number in .0, 1., got 1.5"
  ${ertvr} render ${bad}/opacity-above-one.json --out @OUT@/a.png)
bad_input(values-not-increasing "transfer function values not increasing" "points.1..value: expected a number > 1 .values strictly increasing., got 0.5"
  ${ertvr} render ${bad}/values-not-increasing.json --out @OUT@/a.png)
bad_input(file-and-generator "volume with both file and generator" "volume: expected exactly one of 'file' or 'generator'"
  ${ertvr} render ${bad}/file-and-generator.json --out @OUT@/a.png)
bad_input(unknown-generator "unknown generator (cube)" "volume.generator: expected one of .*got \"cube\""
  ${ertvr} render ${bad}/unknown-generator.json --out @OUT@/a.png)
# JSON has no NaN: the two ways to write one are a string, refused by type, and a number that
# overflows a double, refused by the JSON parser.
bad_input(camera-nan-string "camera at NaN, written as the string \"NaN\"" "camera.look_at.eye.0.: expected a finite number, got \"NaN\""
  ${ertvr} render ${bad}/eye-is-string-nan.json --out @OUT@/a.png)
bad_input(camera-overflow "camera at infinity, written 1e999" "eye-overflows.json: invalid JSON: .*number overflow parsing '1e999'"
  ${ertvr} render ${bad}/eye-overflows.json --out @OUT@/a.png)
bad_input(ring-count-zero "camera ring of 0 views" "camera.ring.count: expected an integer in .1, 3600., got 0"
  ${ertvr} render ${bad}/ring-count-zero.json --out @OUT@/a.png)

# ---- Volume files: layouts, headers, data.
bad_input(raw-unsupported-type "unsupported type: raw float64" "volume.raw.type: expected one of .*got \"float64\""
  ${ertvr} render ${bad}/raw-unsupported-type.json --out @OUT@/a.png)
bad_input(raw-wrong-dims "wrong dims: raw file longer than its dims" "ten-bytes.raw: size: expected 8 bytes .*actual size 10 bytes"
  ${ertvr} render ${bad}/raw-wrong-dims.json --out @OUT@/a.png)
bad_input(raw-zero-dim "raw dims with a 0" "volume.raw.dims.1.: expected an integer in .1, 65536., got 0"
  ${ertvr} render ${bad}/raw-zero-dim.json --out @OUT@/a.png)
bad_input(nrrd-unsupported-type "unsupported type: NRRD double" "double.nrrd: type: unsupported type \"double\""
  ${ertvr} render ${bad}/nrrd-unsupported-type.json --out @OUT@/a.png)
bad_input(nrrd-two-dimensional "NRRD of dimension 2" "two-dimensional.nrrd: dimension: expected 3, got \"2\""
  ${ertvr} render ${bad}/nrrd-two-dimensional.json --out @OUT@/a.png)
bad_input(nrrd-wrong-sizes "wrong dims: NRRD data longer than its sizes" "sizes-too-small.nrrd: data: .*holds 100 data bytes, expected 64"
  ${ertvr} render ${bad}/nrrd-wrong-sizes.json --out @OUT@/a.png)
bad_input(nrrd-unsupported-encoding "NRRD encoding bzip2" "bzip2.nrrd: encoding: unsupported encoding \"bzip2\""
  ${ertvr} render ${bad}/nrrd-unsupported-encoding.json --out @OUT@/a.png)
bad_input(nrrd-bad-magic "NRRD magic NRRD0009" "bad-magic.nrrd: magic: expected NRRD0001..NRRD0005, got \"NRRD0009\""
  ${ertvr} render ${bad}/nrrd-bad-magic.json --out @OUT@/a.png)
bad_input(nifti-short-header "NIfTI file shorter than its header" "short-header.nii: sizeof_hdr: the file holds 100 bytes"
  ${ertvr} render ${bad}/nifti-short-header.json --out @OUT@/a.png)
bad_input(volume-is-a-folder "volume file is a folder" "bad-input/.: cannot open: is a directory"
  ${ertvr} render ${bad}/volume-is-directory.json --out @OUT@/a.png)
# The data is read by the renderer (one block, one renderer): it reports to the launcher.
bad_input(nrrd-corrupted-gzip "gzip stream corrupted (read by the renderer)" "corrupted-gzip.nrrd: data: gzip stream corrupted"
  ${ertvr} render ${bad}/nrrd-corrupted-gzip.json --renderers 1 --blocks 1x1x1 --timeout 20 --out @OUT@/a.png)
bad_input(nrrd-truncated-gzip "gzip stream cut in half (read by the renderer)" "truncated-gzip.nrrd: data: gzip stream truncated after 2033 of 4096 bytes"
  ${ertvr} render ${bad}/nrrd-truncated-gzip.json --renderers 1 --blocks 1x1x1 --timeout 20 --out @OUT@/a.png)
bad_input(nan-voxel "NaN voxel in a float32 volume (read by the renderer)" "nan-voxel.raw: data: voxel .1, 1, 0. is NaN"
  ${ertvr} render ${bad}/nan-voxel.json --renderers 1 --blocks 1x1x1 --timeout 20 --out @OUT@/a.png)
bad_input(info-corrupted-gzip "ertvr info on a corrupted gzip stream" "corrupted-gzip.nrrd: data: gzip stream corrupted"
  ${ertvr} info ${bad}/corrupted-gzip.nrrd)
bad_input(info-unsupported-type "ertvr info on an NRRD of type double" "double.nrrd: type: unsupported type \"double\""
  ${ertvr} info ${bad}/double.nrrd)
bad_input(resample-zero-dims "ertvr resample --dims 0x4x4" "--dims: expected AxBxC with positive integers, got '0x4x4'"
  ${ertvr} resample ${bad}/valid-4x4x4.nrrd @OUT@/r.nrrd --dims 0x4x4)
bad_input(resample-out-not-nrrd "ertvr resample to a .png" "out: expected a file name ending in .nrrd"
  ${ertvr} resample ${bad}/valid-4x4x4.nrrd @OUT@/r.png --dims 2x2x2)

# ---- The command line: decomposition, cluster, output.
bad_input(blocks-zero "v < 1 (--blocks 0x4x4)" "--blocks: expected AxBxC with positive integers, got '0x4x4'"
  ${ertvr} render ${slab} --blocks 0x4x4 --out @OUT@/a.png)
bad_input(blocks-finer-than-macrocells "more blocks along x than macrocells" "--blocks: 8 blocks along x but the volume has only 4 macrocells"
  ${ertvr} render ${slab} --blocks 8x1x1 --out @OUT@/a.png)
bad_input(tiles-fewer-than-compositors "s < c (1 tile, 2 compositors)" "--tiles: 1 tiles for 2 compositors. need s >= c"
  ${ertvr} render ${slab} --tiles 1x1 --compositors 2 --out @OUT@/a.png)
bad_input(tiles-finer-than-pixels "more tiles than pixels along x (--tiles 100x2 on a 64-pixel-wide image)" "--tiles: 100 tiles along x but the image is only 64 pixels wide. need at most one tile per pixel"
  ${ertvr} render ${slab} --tiles 100x2 --out @OUT@/a.png)
bad_input(simulate-tiles-finer-than-pixels "ertvr simulate, more tiles than pixels along y" "--tiles: 600 tiles along y but the image is only 64 pixels high"
  ${ertvr} simulate ${slab} --renderers 2 --tiles 2x600 --cost 1,0,1 --out @OUT@/s.png)
bad_input(renderers-zero "r = 0" "--renderers: expected an integer >= 1, got '0'"
  ${ertvr} render ${slab} --renderers 0 --out @OUT@/a.png)
bad_input(compositors-zero "c = 0" "--compositors: expected an integer >= 1, got '0'"
  ${ertvr} render ${slab} --compositors 0 --out @OUT@/a.png)
bad_input(timeout-zero "--timeout 0" "--timeout: expected an integer >= 1, got '0'"
  ${ertvr} render ${slab} --timeout 0 --out @OUT@/a.png)
bad_input(more-renderers-than-blocks "more renderers than blocks (9 for 2x2x2)" "--blocks: 8 blocks for 9 renderers. need v >= r"
  ${ertvr} render ${slab} --renderers 9 --blocks 2x2x2 --out @OUT@/a.png)
bad_input(simulate-network-malformed "ertvr simulate --network 10 (no bandwidth)" "--network: expected LATENCY_US,BANDWIDTH_GBPS .latency >= 0, bandwidth > 0., got '10'"
  ${ertvr} simulate ${slab} --renderers 2 --network 10 --out @OUT@/s.png)
bad_input(simulate-network-zero-bandwidth "ertvr simulate --network 10,0" "--network: expected LATENCY_US,BANDWIDTH_GBPS .latency >= 0, bandwidth > 0., got '10,0'"
  ${ertvr} simulate ${slab} --renderers 2 --network 10,0 --out @OUT@/s.png)
bad_input(simulate-cost-malformed "ertvr simulate --cost 1,2 (two of three costs)" "--cost: expected SAMPLE_NS,RAY_NS,PIXEL_NS.,MESSAGE_NS. .each >= 0., got '1,2'"
  ${ertvr} simulate ${slab} --renderers 2 --cost 1,2 --out @OUT@/s.png)
bad_input(simulate-without-processes "ertvr simulate without --processes or --renderers" "--processes or --renderers: how many processes to simulate"
  ${ertvr} simulate ${slab} --cost 1,0,1 --out @OUT@/s.png)
bad_input(simulate-more-renderers-than-blocks "ertvr simulate, 9 renderers for 2x2x2 blocks" "--blocks: 8 blocks for 9 renderers. need v >= r"
  ${ertvr} simulate ${slab} --renderers 9 --blocks 2x2x2 --cost 1,0,1 --out @OUT@/s.png)
bad_input(cluster-more-renderers-than-blocks "cluster file with 2 renderers, --blocks 1x1x1" "--blocks: 1 blocks for 2 renderers. need v >= r"
  ${ertvr} render ${slab} --cluster ${bad}/cluster-two-renderers.json --blocks 1x1x1 --out @OUT@/a.png)
bad_input(margin-negative "--margin -1" "--margin: expected an integer >= 0, got '-1'"
  ${ertvr} render ${slab} --method srclb --margin -1 --out @OUT@/a.png)
bad_input(unknown-method "--method bogus" "--method: bogus not in .cyclic,src,srclb,sequential."
  ${ertvr} render ${slab} --method bogus --out @OUT@/a.png)
bad_input(cluster-missing-file "cluster file does not exist" "no-such-cluster.json: cannot open cluster file"
  ${ertvr} render ${slab} --cluster ${bad}/no-such-cluster.json --out @OUT@/a.png)
bad_input(cluster-invalid-json "cluster file is not JSON" "cluster-not-json.json: invalid JSON"
  ${ertvr} render ${slab} --cluster ${bad}/cluster-not-json.json --out @OUT@/a.png)
bad_input(cluster-no-renderers "cluster file with no renderers" "cluster-no-renderers.json: renderers: expected a non-empty array of endpoints"
  ${ertvr} render ${slab} --cluster ${bad}/cluster-no-renderers.json --out @OUT@/a.png)
bad_input(cluster-unknown-key "cluster file with a misspelt key" "cluster-unknown-key.json: unknown key 'renderer'"
  ${ertvr} render ${slab} --cluster ${bad}/cluster-unknown-key.json --out @OUT@/a.png)
bad_input(cluster-bad-scheme "endpoint http:// instead of tcp://" "cannot connect to http://127.0.0.1:7100: Protocol not supported"
  ${ertvr} render ${slab} --cluster ${bad}/cluster-bad-scheme.json --out @OUT@/a.png)
# Nothing listens on port 1: the launcher must give up after --timeout (1 s; `timeout 10` catches a hang).
bad_input(unreachable-endpoints "unreachable endpoints (tcp://127.0.0.1:1), --timeout 1" "no answer within 1 s while waiting for every service to finish its setup.*no ready from: tcp://127.0.0.1:1"
  timeout 10 ${ertvr} render ${slab} --cluster ${bad}/cluster-unreachable.json --timeout 1 --out @OUT@/a.png)
bad_input(shutdown-services-without-cluster "--shutdown-services without --cluster" "--shutdown-services: only with --cluster"
  ${ertvr} render ${slab} --shutdown-services --out @OUT@/a.png)
bad_input(wait-without-cluster "--wait without --cluster" "--wait: only with --cluster"
  ${ertvr} render ${slab} --wait 5 --out @OUT@/a.png)
bad_input(local-and-cluster "--local with --cluster" "--local and --cluster exclude each other"
  ${ertvr} render ${slab} --local --cluster ${bad}/cluster-unreachable.json --out @OUT@/a.png)
# ertvr serve refuses a reachable address without a token before it starts any service.
bad_input(serve-public-without-token "ertvr serve on a non-loopback address without --token" "--http 0.0.0.0:8080: an address other than loopback needs --token TOKEN"
  ${ertvr} serve ${slab} --http 0.0.0.0:8080)
bad_input(serve-bad-http "ertvr serve --http without a port" "--http: expected ADDR:PORT"
  ${ertvr} serve ${slab} --http 127.0.0.1)
bad_input(serve-port-taken "ertvr serve --http on a port already bound" "--http: cannot listen on 127.0.0.1:[0-9]+"
  python3 ${CMAKE_CURRENT_SOURCE_DIR}/hold_port.py ${ertvr} serve ${slab} --renderers 1 --blocks 1x1x1 --http 127.0.0.1:@PORT@)
bad_input(curve-key-alone "--curve-key without --curve-server" "--curve-key and --curve-server go together"
  ${ertvr} render ${slab} --curve-key ${bad}/no-such.key --out @OUT@/a.png)
bad_input(curve-key-missing "CURVE key file does not exist" "no-such.key: cannot open key file"
  ${ertvr} render ${slab} --curve-key ${bad}/no-such.key --curve-server ${bad}/no-such.pub --out @OUT@/a.png)
# The folder of --out is a file: the frame renders, then nothing can be written.
bad_input(out-folder-is-a-file "--out inside a file (not a folder)" "cannot create directories: Not a directory .*ten-bytes.raw"
  ${ertvr} render ${slab} --out ${bad}/ten-bytes.raw/a.png)

# ---- HDF5 volumes: the files are written at test time by make_hdf5_inputs (the fixture hdf5_inputs).
set(h5 ${CMAKE_CURRENT_BINARY_DIR}/hdf5-inputs)
function(hdf5_bad_input name case regex)
  bad_input(${name} "${case}" "${regex}" ${ARGN})
  set_property(TEST cli/bad-input/${name} APPEND PROPERTY FIXTURES_REQUIRED hdf5_inputs)
endfunction()
bad_input(hdf5-no-dataset-key "HDF5 file without a dataset named in the scene" "volume: missing required key 'dataset'"
  ${ertvr} render ${bad}/hdf5-no-dataset.json --out @OUT@/a.png)
hdf5_bad_input(hdf5-missing-dataset "HDF5 dataset not in the file" "volume.h5: dataset /scans/missing: no such dataset in the file .datasets: /scans/ct."
  ${ertvr} render ${h5}/missing-dataset.json --out @OUT@/a.png)
hdf5_bad_input(hdf5-truncated "HDF5 file cut in half" "truncated.h5: open: HDF5 cannot open it: truncated file"
  ${ertvr} render ${h5}/truncated.json --out @OUT@/a.png)
hdf5_bad_input(hdf5-not-hdf5 "a .h5 file that is not HDF5" "not-hdf5.h5: format: not an HDF5 file"
  ${ertvr} render ${h5}/not-hdf5.json --out @OUT@/a.png)
hdf5_bad_input(info-hdf5-unsupported-type "ertvr info on an HDF5 dataset of int32" "int32.h5: dataset /v: unsupported type: int32"
  ${ertvr} info ${h5}/int32.h5 --dataset /v)
hdf5_bad_input(info-hdf5-rank-2 "ertvr info on a 2-D HDF5 dataset" "rank2.h5: dataset /v: rank 2; expected a 3-D dataset"
  ${ertvr} info ${h5}/rank2.h5 --dataset /v)
hdf5_bad_input(resample-hdf5-missing-dataset "ertvr resample naming a dataset not in the file" "volume.h5: dataset /nope: no such dataset"
  ${ertvr} resample ${h5}/volume.h5 @OUT@/out.nrrd --dims 4x4x4 --dataset /nope)

# ---- The services' command lines.
bad_input(render-port-in-use "ertvr-render --bind on a port already bound" "cannot bind tcp://127.0.0.1:[0-9]+: Address already in use"
  python3 ${CMAKE_CURRENT_SOURCE_DIR}/hold_port.py ${render_bin} --bind tcp://127.0.0.1:@PORT@)
bad_input(composite-port-in-use "ertvr-composite --bind on a port already bound" "cannot bind tcp://127.0.0.1:[0-9]+: Address already in use"
  python3 ${CMAKE_CURRENT_SOURCE_DIR}/hold_port.py ${composite_bin} --bind tcp://127.0.0.1:@PORT@)
bad_input(render-bind-nonsense "ertvr-render --bind nonsense" "cannot bind nonsense: Invalid argument"
  ${render_bin} --bind nonsense)
bad_input(composite-idle-timeout-zero "ertvr-composite --idle-timeout 0" "--idle-timeout: .*0"
  ${composite_bin} --idle-timeout 0)
bad_input(render-curve-without-allowed "ertvr-render --curve-key without --curve-allowed" "--curve-key needs --curve-allowed"
  ${render_bin} --curve-key ${bad}/no-such.key)
bad_input(render-unknown-log-level "ertvr-render --log-level loud" "log level: expected error, warn, info or debug, got 'loud'"
  ${render_bin} --log-level loud)

# ---- Peers that speak wrongly: the services must drop what they are sent, log it, and serve on
# (bad_peer.py renders through them afterwards).
foreach(mode IN ITEMS version garbage raw)
  add_test(NAME cli/bad-input/peer-${mode}
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/bad_peer.py $<TARGET_FILE_DIR:ertvr> ${slab} ${mode})
  set_tests_properties(cli/bad-input/peer-${mode} PROPERTIES TIMEOUT 90 FIXTURES_REQUIRED ertvr_services)
endforeach()
describe_bad_input(peer-version "a peer speaking another protocol version (0, 65535)")
describe_bad_input(peer-garbage "random bytes in ZeroMQ messages (half behind a valid header)")
describe_bad_input(peer-raw "4 KiB of random bytes on the TCP port, no ZeroMQ handshake")
