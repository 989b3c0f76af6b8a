# KDMR Tuner: REST API and dashboard on one port.
#   docker build -t kdmr-tuner .
#   docker run --rm -p 8000:8000 -v kdmr-data:/data kdmr-tuner
# The install steps are the README's (a venv, then `pip install .`); tests/test_packaging.py
# runs the same steps and the same health check outside Docker, since no engine runs in CI.

FROM python:3.11-slim AS build
WORKDIR /src
COPY pyproject.toml README.md ./
COPY kdmr_core ./kdmr_core
COPY server ./server
COPY web ./web
RUN python -m venv /opt/kdmr \
 && /opt/kdmr/bin/pip install --no-cache-dir --upgrade pip \
 && /opt/kdmr/bin/pip install --no-cache-dir .

FROM python:3.11-slim
RUN groupadd --gid 10001 kdmr \
 && useradd --create-home --uid 10001 --gid 10001 kdmr \
 && mkdir -p /data \
 && chown 10001:10001 /data
COPY --from=build /opt/kdmr /opt/kdmr
ENV PATH=/opt/kdmr/bin:$PATH \
    OPENBLAS_NUM_THREADS=1 \
    OMP_NUM_THREADS=1 \
    NUMBA_CACHE_DIR=/opt/kdmr/numba-cache \
    KDMR_DATA_DIR=/data
# compile the numba kernels now, so a container's first request does not pay ~20 s of JIT;
# the cache must stay writable by the user that runs the server, or numba ignores it
RUN kdmr warm-up \
 && chown -R 10001:10001 /opt/kdmr/numba-cache
USER 10001:10001
VOLUME ["/data"]
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
  CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status != 200)"]
CMD ["kdmr", "serve", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data"]
