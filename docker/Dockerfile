# The simulator image: sitl-bridge installed from this repository, run as a non-root user.
#   docker build -f docker/Dockerfile -t sitl-bridge:local .      (from the repository root)
#   docker run --rm sitl-bridge:local aircraft list
# Not built on the project's machines (no Docker engine there): see docker/README.md.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

RUN useradd --create-home --uid 1000 --shell /usr/sbin/nologin sitl

WORKDIR /opt/sitl-bridge
COPY pyproject.toml setup.py README.md ./
COPY sitl ./sitl
COPY bridge ./bridge
COPY missions ./missions
# numba and llvmlite come as wheels; the install compiles the kernels ahead of time
# (setup.py -> python -m sitl.aot build: a C compiler, then removed), so that sitl runs
# without loading numba (about 85 MB resident instead of 210 MB)
RUN apt-get update \
    && apt-get install -y --no-install-recommends gcc libc6-dev \
    && pip install . \
    && apt-get purge -y gcc libc6-dev && apt-get autoremove -y \
    && rm -rf /var/lib/apt/lists/* build *.egg-info

USER sitl
# relative paths (missions/book-scenario.plan) resolve against the repository copy
ENTRYPOINT ["sitl"]
CMD ["--help"]
