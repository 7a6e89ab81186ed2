# The simulator image: sitl-bridge installed from this repository, run as a non-root user.
#   docker build -f docker/Dockerfile -t sitl-bridge:local .      (from the repository root)
#   docker run --rm sitl-bridge:local aircraft list
# Not built on the project's machines (no Docker engine there): see docker/README.md.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# numba and llvmlite come as wheels: no compiler needed
RUN useradd --create-home --uid 1000 --shell /usr/sbin/nologin sitl

WORKDIR /opt/sitl-bridge
COPY pyproject.toml README.md ./
COPY sitl ./sitl
COPY bridge ./bridge
COPY missions ./missions
RUN pip install . && rm -rf build *.egg-info

USER sitl
# compiled kernels are cached under ~/.cache/sitl-bridge (the sitl user's home);
# relative paths (missions/book-scenario.plan) resolve against the repository copy
ENTRYPOINT ["sitl"]
CMD ["--help"]
