# Keys and defaults: pact.config.stages.LoggerConfig.
kind: csv
