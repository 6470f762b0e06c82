"""The REST API's routers, one module per resource (each an ``APIRouter``)."""
