"""experiment audit list; fits, comparisons and joint fits marked stale when a curve is derived again

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-16 21:00:00
"""
import sqlalchemy as sa
from alembic import op

revision = '0006'
down_revision = '0005'
branch_labels = None
depends_on = None

RESULT_TABLES = ('fit_results', 'model_comparisons', 'joint_fits')


def upgrade() -> None:
    op.create_table(
        'experiment_audit',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('experiment_id', sa.Integer(), nullable=False),
        sa.Column('at', sa.DateTime(timezone=True), nullable=False),
        sa.Column('user_id', sa.Integer(), nullable=True),
        sa.Column('user_email', sa.String(length=320), nullable=False),
        sa.Column('action', sa.String(length=32), nullable=False),
        sa.Column('changes', sa.JSON(), nullable=False),
        sa.Column('reason', sa.Text(), nullable=False),
        sa.ForeignKeyConstraint(['experiment_id'], ['experiments.id'], ondelete='CASCADE'),
        sa.ForeignKeyConstraint(['user_id'], ['users.id'], ondelete='SET NULL'),
        sa.PrimaryKeyConstraint('id'),
    )
    with op.batch_alter_table('experiment_audit', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_experiment_audit_experiment_id'), ['experiment_id'],
                              unique=False)
    for table in RESULT_TABLES:
        with op.batch_alter_table(table, schema=None) as batch_op:
            batch_op.add_column(sa.Column('stale', sa.Boolean(), nullable=False,
                                          server_default=sa.false()))
            batch_op.add_column(sa.Column('stale_since', sa.DateTime(timezone=True), nullable=True))


def downgrade() -> None:
    for table in reversed(RESULT_TABLES):
        with op.batch_alter_table(table, schema=None) as batch_op:
            batch_op.drop_column('stale_since')
            batch_op.drop_column('stale')
    with op.batch_alter_table('experiment_audit', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_experiment_audit_experiment_id'))
    op.drop_table('experiment_audit')
