# wdtgen runtime image: the CLI with its runtime extras (nav, pirl, distributed, interop), no dev
# tools, running as the unprivileged user `wdtgen`. `docker run wdtgen` prints the CLI help.
#
#   docker build -t wdtgen .                                    # CPU PyTorch (default)
#   docker build -t wdtgen --build-arg TORCH_SPEC="torch==2.13.0" \
#       --build-arg TORCH_INDEX=https://download.pytorch.org/whl/cpu .
#   docker build -t wdtgen --build-arg EXTRAS="nav,distributed,interop" .   # without PyTorch
#
# Maps are mounted read-only at /maps (WDTGEN_MAPS_DIR; Gibson/Habitat data is not bundled),
# stores are written to the volume /stores (the working directory):
#   docker run --rm -v /data/gibson-topdown:/maps:ro -v "$PWD/stores":/stores \
#       --user "$(id -u):$(id -g)" wdtgen build --map Bowlus -o /stores
#   docker run --rm -v "$PWD/stores":/stores wdtgen inspect --verify /stores/Bowlus.zarr
# (--user makes the stores yours on the host; without it they belong to uid 1000.)
FROM python:3.11-slim

# CPU build of PyTorch: the spec and the index to install it from (PyTorch's CPU-only wheel
# index keeps the multi-GB CUDA libraries out of the image). Empty TORCH_SPEC: no PyTorch.
ARG TORCH_SPEC="torch"
ARG TORCH_INDEX="https://download.pytorch.org/whl/cpu"
ARG EXTRAS="nav,pirl,distributed,interop"

RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/wdtgen
COPY pyproject.toml README.md ./
COPY wdtgen ./wdtgen
COPY antennas ./antennas
RUN if [ -n "$TORCH_SPEC" ]; then \
        pip install --no-cache-dir --index-url "$TORCH_INDEX" "$TORCH_SPEC"; \
    fi \
    && pip install --no-cache-dir ".[${EXTRAS}]" \
    && rm -rf /opt/wdtgen/build

RUN useradd --create-home --uid 1000 --shell /usr/sbin/nologin wdtgen \
    && mkdir -p /stores /maps \
    && chown wdtgen:wdtgen /stores
ENV WDTGEN_MAPS_DIR=/maps \
    MPLCONFIGDIR=/tmp/matplotlib \
    PYTHONUNBUFFERED=1
VOLUME ["/stores"]
WORKDIR /stores
USER wdtgen
ENTRYPOINT ["wdtgen"]
CMD ["--help"]
