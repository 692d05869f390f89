"""Zenoh plumbing shared by every UNO Push process (sessions, router, asyncio bridge)."""
