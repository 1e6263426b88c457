"""Known-device cookies: proof that this browser has signed in to an account before.

The cookie is ``<user id>.<expiry>.<HMAC-SHA256>`` keyed with the user's password hash (a
salted secret that never leaves the server), so it needs no table and no server key, cannot
be made without the account's password having been given once, and stops working when the
password changes. It grants nothing but passage through an address lock-out of the sign-in
rate limit; the account's own limit and the password check still apply.
"""

from __future__ import annotations

import hashlib
import hmac
import time

from backend.db.tables import User

DEVICE_COOKIE = "slimtube_device"


def _mac(user: User, expiry: int) -> str:
    return hmac.new(user.password_hash.encode(), f"{user.id}.{expiry}".encode(),
                    hashlib.sha256).hexdigest()


def issue(user: User, ttl_s: int) -> str:
    expiry = int(time.time()) + ttl_s
    return f"{user.id}.{expiry}.{_mac(user, expiry)}"


def vouches_for(cookie: str | None, user: User | None) -> bool:
    """True when ``cookie`` is an unexpired known-device cookie of ``user``."""
    if not cookie or user is None or len(cookie) > 200:
        return False
    parts = cookie.split(".")
    if len(parts) != 3 or not parts[0].isdigit() or not parts[1].isdigit():
        return False
    user_id, expiry = int(parts[0]), int(parts[1])
    if user_id != user.id or expiry < time.time():
        return False
    return hmac.compare_digest(parts[2], _mac(user, expiry))
