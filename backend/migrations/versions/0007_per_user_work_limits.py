"""per-user limits on queued and running work (admins' overrides of the defaults); series
arrays stored uncompressed on PostgreSQL, so that a streamed export reads a byte range of
an array without decompressing everything before it

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-16 20:10:00
"""
import sqlalchemy as sa
from alembic import op

revision = '0007'
down_revision = '0006'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('users', schema=None) as batch_op:
        batch_op.add_column(sa.Column('max_active_runs', sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column('max_active_run_hours', sa.Float(), nullable=True))
        batch_op.add_column(sa.Column('max_active_jobs', sa.Integer(), nullable=True))
    if op.get_bind().dialect.name == 'postgresql':
        # EXTERNAL: out-of-line TOAST without compression; substr() then reads only the
        # pages of the slice. Arrays already stored are rewritten (concatenation detoasts)
        # so that they are stored the new way too; small ones are never toasted.
        op.execute("ALTER TABLE series_arrays ALTER COLUMN data SET STORAGE EXTERNAL")
        op.execute("UPDATE series_arrays SET data = data || ''::bytea "
                   "WHERE octet_length(data) > 2000")


def downgrade() -> None:
    if op.get_bind().dialect.name == 'postgresql':
        op.execute("ALTER TABLE series_arrays ALTER COLUMN data SET STORAGE EXTENDED")
    with op.batch_alter_table('users', schema=None) as batch_op:
        batch_op.drop_column('max_active_jobs')
        batch_op.drop_column('max_active_run_hours')
        batch_op.drop_column('max_active_runs')
