# wdtgen with all extras; `docker run wdtgen` prints the CLI help.
# Mount Gibson/Habitat maps (not bundled) and point WDTGEN_MAPS_DIR at them:
#   docker run -v /data/gibson-topdown:/maps -e WDTGEN_MAPS_DIR=/maps wdtgen build --map Bowlus
FROM python:3.11-slim
ARG TORCH_SPEC="torch==2.13.0"
RUN apt-get update && apt-get install -y --no-install-recommends libgomp1 && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/wdtgen
COPY pyproject.toml README.md ./
COPY wdtgen ./wdtgen
COPY antennas ./antennas
RUN pip install --no-cache-dir "$TORCH_SPEC" && pip install --no-cache-dir '.[all]'
WORKDIR /work
ENTRYPOINT ["wdtgen"]
CMD ["--help"]
