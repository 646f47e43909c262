# Hydra's default job logging, with third-party chatter kept at WARNING.
version: 1
formatters:
  simple:
    format: "[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"
handlers:
  console:
    class: logging.StreamHandler
    formatter: simple
    stream: ext://sys.stdout
  file:
    class: logging.FileHandler
    formatter: simple
    filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
root:
  level: INFO
  handlers: [console, file]
loggers:
  alembic: {level: WARNING}
  mlflow: {level: WARNING}
  urllib3: {level: WARNING}
  matplotlib: {level: WARNING}
  PIL: {level: WARNING}
disable_existing_loggers: false
