# One image for every coexplore service; compose.yaml picks the command.
FROM python:3.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
WORKDIR /app

COPY pyproject.toml README.md ./
COPY common ./common
COPY services ./services
COPY bench ./bench
COPY missions ./missions
COPY deploy/zenoh ./deploy/zenoh
RUN pip install .

# The services reach each other through the zenoh router on 7447; the VLM stub serves 8901.
EXPOSE 7447 8901
CMD ["coexplore", "--help"]
