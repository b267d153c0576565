openapi: 3.1.0
info:
  title: Delineate
  description: Road networks from orthophotos and elevation models, and certified stereo correspondences,
    as OGC API – Processes.
  version: see /health
paths:
  /:
    get:
      tags:
      - Capabilities
      summary: Landing page
      operationId: landing__get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                additionalProperties: true
                type: object
                title: Response Landing  Get
        '500':
          description: Error
          content:
            application/problem+json:
              schema:
                type: object
        '404':
          description: Error
          content:
            application/problem+json:
              schema:
                type: object
  /health:
    get:
      tags:
      - Capabilities
      summary: Liveness probe
      operationId: health_health_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                additionalProperties:
                  type: string
                type: object
                title: Response Health Health Get
        '500':
          description: Error
          content:
            application/problem+json:
              schema:
                type: object
