kind: csv
project: pact
mode: offline
dir: ${paths.output_dir}/logs
tags: []
