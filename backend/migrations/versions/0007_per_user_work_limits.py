"""per-user limits on queued and running work (admins' overrides of the defaults)

Revision ID: 0007
Revises: 0005
Create Date: 2026-12-16 20:10:00
"""
from alembic import op
import sqlalchemy as sa


revision = '0007'
down_revision = '0005'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('users', schema=None) as batch_op:
        batch_op.add_column(sa.Column('max_active_runs', sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column('max_active_run_hours', sa.Float(), nullable=True))
        batch_op.add_column(sa.Column('max_active_jobs', sa.Integer(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('users', schema=None) as batch_op:
        batch_op.drop_column('max_active_jobs')
        batch_op.drop_column('max_active_run_hours')
        batch_op.drop_column('max_active_runs')
