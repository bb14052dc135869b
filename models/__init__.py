"""Swappable force models: Stokes drag, lubrication, linear-spring contacts, friction laws."""
