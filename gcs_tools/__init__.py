"""gcs_tools."""
