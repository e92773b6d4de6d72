import os
import tempfile

# Tests never write into the repository's results store.
os.environ.setdefault("PARTIVAL_STORE", tempfile.mkdtemp(prefix="partival-store-"))
