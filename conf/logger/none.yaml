# Keys and defaults: pact.config.stages.LoggerConfig.
kind: none
