"""simulation names and notes, and how a run or sweep was specified (groups)

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-16 18:00:00
"""
import sqlalchemy as sa
from alembic import op

revision = '0005'
down_revision = '0004'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('simulations', schema=None) as batch_op:
        batch_op.add_column(sa.Column('name', sa.String(length=200), nullable=False,
                                      server_default=''))
        batch_op.add_column(sa.Column('notes', sa.Text(), nullable=False, server_default=''))
        batch_op.add_column(sa.Column('groups', sa.JSON(), nullable=True))
    with op.batch_alter_table('sweeps', schema=None) as batch_op:
        batch_op.add_column(sa.Column('base_groups', sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('sweeps', schema=None) as batch_op:
        batch_op.drop_column('base_groups')
    with op.batch_alter_table('simulations', schema=None) as batch_op:
        batch_op.drop_column('groups')
        batch_op.drop_column('notes')
        batch_op.drop_column('name')
