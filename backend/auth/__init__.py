"""Accounts: password hashing, bearer tokens (browser sessions and personal API tokens),
sign-in rate limiting, user records."""
