# Every artefact of every stage lives under output_dir; two runs with different output dirs never
# touch each other. Relative paths are taken from the directory pact was launched in.
output_dir: outputs
data_dir: ${paths.output_dir}/data
runs_dir: ${paths.output_dir}/runs
report_dir: ${paths.output_dir}/report
